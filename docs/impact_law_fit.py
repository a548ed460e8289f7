"""Least-squares fit of the rim law's defaults (ImpactLaw) to the side-by-side figures of SPEC
section 2. Run: ``.venv/bin/python docs/impact_law_fit.py``; the output is in docs/impact_law.md.

The rim's tangential impulse is J_t = -(1 - ratio) m u on the contact point's slip
u = v_t - omega r, so one parameter (ratio, the spinless tangential ratio) sets the tangential
ratio and the outgoing spin of every bounce; the friction bound does not bind on these bounces.
Each residual is scaled by the tolerance the tests hold it to (ratios 0.03, spin 1 rad/s).
"""

import math

import numpy as np

from airhockey.systems.puck_impacts import ImpactLaw

R = 0.03165
# (speed, incidence from the normal [deg], incoming spin [rad/s]) -> measured, and what is measured
BOUNCE = [
    ((1.5, 45.0, 0.0), "ratio", 0.8525, 0.03),  # 0.846-0.859 at 20-70 deg
    ((1.5, 45.0, 0.0), "spin_ratio", 0.308, 0.03),  # omega r / v_t after the bounce, 0.306-0.310
    ((1.5, 45.0, -10.0), "ratio", 0.804, 0.03),
    ((1.5, 45.0, 10.0), "ratio", 0.897, 0.03),
    ((1.5, 45.0, -10.0), "spin", 3.2, 1.0),
    ((1.5, 45.0, 10.0), "spin", 16.6, 1.0),
]


def predict(law, speed, incidence, spin, quantity):
    a = math.radians(incidence)
    v_n, v_t = -speed * math.cos(a), speed * math.sin(a)
    _, v_t_out, w_out = law.rim_bounce(v_n, v_t, spin, R)
    return {"ratio": v_t_out / v_t, "spin_ratio": w_out * R / v_t, "spin": w_out}[quantity]


def residuals(ratio):
    law = ImpactLaw(rim_tangential_ratio=ratio)
    return np.array([(predict(law, *case, q) - value) / tol for case, q, value, tol in BOUNCE])


def main():
    grid = np.arange(0.80, 0.90, 0.0005)
    costs = [float(np.sum(residuals(x) ** 2)) for x in grid]
    best = float(grid[int(np.argmin(costs))])
    print(f"rim_tangential_ratio = {best:.4f} (cost {min(costs):.3f})")
    law = ImpactLaw(rim_tangential_ratio=best)
    for case, q, value, _ in BOUNCE:
        print(f"  {case} {q}: measured {value}, law {predict(law, *case, q):.4f}")
    # e_n: the middle of each measured range (0.740-0.743 up to 1.5 m/s, 0.718-0.723 at 3 m/s).
    slow, fast = 0.5 * (0.740 + 0.743), 0.5 * (0.718 + 0.723)
    print(
        f"rim_restitution = {slow:.4f}, rim_restitution_drop = {slow - fast:.4f} "
        "(rim_slow_speed 1.5, rim_fast_speed 3.0)"
    )


if __name__ == "__main__":
    main()
