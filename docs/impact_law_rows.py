"""Issue 32's side-by-side rows, measured in the running world with the tests' own probes
(tests/test_puck_physics.py). Run: ``.venv/bin/python docs/impact_law_rows.py [PUCK_YAML]``,
PUCK_YAML an override of the scenarios' ``puck:`` section, e.g.
``'{mallet_tangential_restitution: 0.0}'`` for the sticking mallet law before it. The figures
are in docs/impact_law.md.
"""

import functools
import math
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

import conftest  # noqa: E402
import test_puck_physics as probes  # noqa: E402


def main(puck_yaml: str | None) -> None:
    overrides = None if puck_yaml is None else f"puck: {puck_yaml}"
    # The probes build their worlds through this name; the override reaches every one of them.
    probes.make_sim = functools.partial(conftest.make_sim, overrides=overrides)
    planar = probes.make_sim("planar")

    def e_n(speed, incidence):
        before, after = probes.bounce_off_top_rim(planar, speed, incidence)
        return -after[4] / before[4]

    slow = [e_n(s, a) for s in (0.5, 1.0, 1.5) for a in (20, 45, 70)]
    print(f"rim e_n, 0.5-1.5 m/s, 20-70 deg: {min(slow):.4f}-{max(slow):.4f} (reference 0.740-0.743)")
    fast = [e_n(3.0, a) for a in (20, 45, 70)]
    print(f"rim e_n, 3 m/s: {min(fast):.4f}-{max(fast):.4f} (reference 0.718-0.723)")
    for spin, ratio, spin_after in ((-10.0, 0.804, 3.2), (10.0, 0.897, 16.6)):
        before, after = probes.bounce_off_top_rim(planar, 1.5, 45.0, spin=spin, clearance=0.002)
        print(
            f"incoming spin {spin:+.0f} rad/s: tangential ratio {after[3] / before[3]:.3f} (reference {ratio}), "
            f"spin after {after[5]:.2f} rad/s (reference {spin_after})"
        )
    for scenario in ("planar", "iiwa"):
        strike, _ = probes.strike_ratio(scenario, accel=6.0, touch_speed=1.0, top_speed=1.3)
        pushes = [
            probes.strike_ratio(scenario, accel=3.0, touch_speed=s, top_speed=s, coast=0.1)[0] for s in (0.2, 0.3, 0.45)
        ]
        print(
            f"{scenario}: strike ratio {strike:.3f} (reference 1.53), "
            f"slow pushes {min(pushes):.3f}-{max(pushes):.3f} (reference 1.32)"
        )
    for speed in (0.2, 0.3, 0.45):
        _, puck, k = probes.push_across("iiwa", speed)
        print(
            f"iiwa push across the table at {speed} m/s: spin 0.1 s on {abs(puck[k + 100, 5]):.2f} rad/s (reference about 1.4)"
        )
    for lateral in (0.01, 0.02):
        _, spin = probes.strike_ratio("iiwa", accel=3.0, touch_speed=0.3, top_speed=0.3, coast=0.1, lateral=lateral)
        print(f"iiwa push at 0.3 m/s, {lateral * 100:.0f} cm off centre: spin {abs(spin):.2f} rad/s")
    for angle in (0.0, 20.0):
        end = probes.prepare_push(angle)[-1]
        print(
            f"squeezed against the long rim at {angle:.0f} deg: ends at {math.hypot(end[3], end[4]):.3f} m/s (reference 0.06)"
        )


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else None)
