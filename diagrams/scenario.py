"""Scenarios: typed dataclasses loaded from YAML (``models/scenarios/*.yaml``).

A scenario says which robots stand at which end of the table and sets every physical and
refereeing parameter of the world. It is loaded with pydrake's ``yaml_load_typed``, which rejects
unknown keys; :func:`Scenario.validate` then rejects bad values with a message that names the field.

Example::

    scenario = load_scenario("iiwa_vs_iiwa", overrides="puck: {rim_restitution: 0.7}")
"""

import dataclasses
import math
import types
import typing
from pathlib import Path

import yaml
from pydrake.common.yaml import yaml_load_typed

from ..systems.puck_impacts import ImpactLaw
from ..systems.referee import RefereeRules
from ..systems.robot_specs import ROBOT_SPECS, model_path
from ..systems.table_geometry import TableGeometry

SCENARIO_DIR = model_path("scenarios")
SIDES = ("home", "away")


class ScenarioError(ValueError):
    """A scenario that cannot be loaded or has a bad value; the message names the field."""


@dataclasses.dataclass
class RobotConfig:
    """One robot at one end of the table."""

    kind: str = "iiwa"
    """``iiwa`` (7-DoF KUKA LBR iiwa14) or ``planar`` (the 3-DoF planar arm)."""
    side: str = "home"
    """``home``: base at (-1.51, 0, -0.1) in T, defends x < 0. ``away``: (+1.51, 0, -0.1), yawed 180 deg."""
    kp: list[float] | None = None
    """Joint stiffness gains [N m/rad]; default: the reference gains of SPEC section 4."""
    kd: list[float] | None = None
    """Joint damping gains [N m s/rad], applied implicitly by the plant; default: SPEC section 4."""
    mallet_friction: float | None = None
    """Coulomb coefficient of mallet-puck impacts; default 1.0 on the iiwa, 0.0 on the planar arm."""


_TABLE = TableGeometry()


@dataclasses.dataclass
class TableConfig:
    """Table geometry (SPEC section 2); the frame T is centred on the playing surface. The
    defaults are ``systems.table_geometry.TableGeometry``'s, which holds half of each length."""

    length: float = 2 * _TABLE.half_length
    """Distance between the short rims' inner faces [m] (rims at x = +-length/2)."""
    width: float = 2 * _TABLE.half_width
    """Distance between the long rims' inner faces [m] (rims at y = +-width/2)."""
    goal_width: float = 2 * _TABLE.goal_half_width
    """Width of each goal mouth [m], centred on y = 0."""
    puck_radius: float = _TABLE.puck_radius
    """[m]"""

    def geometry(self) -> TableGeometry:
        """The geometry these fields set (for the impact law, the referee and the shot counter)."""
        return TableGeometry(self.length / 2, self.width / 2, self.goal_width / 2, self.puck_radius)


_LAW = ImpactLaw()


@dataclasses.dataclass
class PuckPhysicsConfig:
    """The analytic impact law and the puck's damping; the law's fields mirror
    ``systems.puck_impacts.ImpactLaw``, whose defaults (SPEC section 2) they take."""

    rim_restitution: float = _LAW.rim_restitution
    """Normal restitution e_n of rim bounces at puck speeds up to ``rim_slow_speed``."""
    rim_restitution_drop: float = _LAW.rim_restitution_drop
    """e_n is this much lower from ``rim_fast_speed`` on, linear in the speed in between."""
    rim_slow_speed: float = _LAW.rim_slow_speed
    """[m/s]"""
    rim_fast_speed: float = _LAW.rim_fast_speed
    """[m/s]"""
    rim_tangential_ratio: float = _LAW.rim_tangential_ratio
    """v_t' / v_t of a rim bounce without incoming spin; the impulse acts on the contact point's
    slip v_t - omega r, so spin changes it (and the outgoing spin)."""
    rim_friction: float = _LAW.rim_friction
    """Coulomb bound of the rim's tangential impulse."""
    mallet_restitution: float = _LAW.mallet_restitution
    """Restitution e of mallet hits (an infinitely heavy mallet) from ``mallet_fast_speed`` on."""
    mallet_restitution_drop: float = _LAW.mallet_restitution_drop
    """e is this much lower up to ``mallet_slow_speed``, linear in between."""
    mallet_slow_speed: float = _LAW.mallet_slow_speed
    """[m/s] relative speed at the hit."""
    mallet_fast_speed: float = _LAW.mallet_fast_speed
    """[m/s]"""
    contact_time: float = _LAW.contact_time
    """[s] The soft mallet contact's duration: the law reads the mallet's velocity this much after
    first touch, and squeezes a puck that would meet a rim and the mallet within it."""
    mallet_tangential_restitution: float = _LAW.mallet_tangential_restitution
    """Tangential restitution of mallet hits (the share of the contact point's slip returned) up
    to ``mallet_slow_speed``, 0 (sticking) from ``mallet_fast_speed`` on, bounded by the mallet's
    friction: a slow push leaves more spin than a sticking contact."""
    linear_damping: float = 0.005
    """Puck linear damping per axis [N s/m]; speed decays as exp(-damping / mass * t)."""
    yaw_damping: float = 2e-6
    """Puck yaw damping [N m s/rad]."""
    gate_contacts: bool = True
    """Skip the 1 kHz impact check in control steps where no contact can occur (exact; tested)."""

    def impact_law(self) -> ImpactLaw:
        """The law these fields set (for the world, the filter and the skills' predictions)."""
        return ImpactLaw(**{f.name: getattr(self, f.name) for f in dataclasses.fields(ImpactLaw)})


_RULES = RefereeRules()


@dataclasses.dataclass
class RefereeConfig:
    """Tournament rules (SPEC section 8); the fields and defaults of
    ``systems.referee.RefereeRules``, which takes the table from the scenario's."""

    fault_time: float = _RULES.fault_time
    """A fault is called when the puck stays on one side longer than this [s] with |x| >= neutral_zone."""
    neutral_zone: float = _RULES.neutral_zone
    """Half-width of the central band [m] for the fault and stall rules."""
    stall_speed: float = _RULES.stall_speed
    """The puck is stalled (and re-served, no fault) when |x| < neutral_zone and |x_dot| < this [m/s]."""
    faults_per_point: int = _RULES.faults_per_point
    """Every n-th fault of a robot gives a point to its opponent."""
    serve_x: list[float] = dataclasses.field(default_factory=lambda: list(_RULES.serve_x))
    """Serve distance from the centre line [m], uniform, on the serving side."""
    serve_y: float = _RULES.serve_y
    """Serve |y| bound [m], uniform in [-serve_y, serve_y]."""
    serve_speed: list[float] = dataclasses.field(default_factory=lambda: list(_RULES.serve_speed))
    """Serve speed range [m/s]; the tournament serves at rest. Heading is uniform over all angles."""
    first_serve: str = _RULES.first_serve
    """``random``, ``home`` or ``away``: the side of the first serve."""
    end_episode_on_goal: bool = _RULES.end_episode_on_goal
    """Stop the simulator (ReachedTermination) when a goal is scored."""

    def rules(self, table: TableGeometry) -> RefereeRules:
        """The referee's rules these fields set, on ``table``."""
        values = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        values.update(serve_x=tuple(self.serve_x), serve_speed=tuple(self.serve_speed))
        return RefereeRules(table=table, **values)


@dataclasses.dataclass
class Scenario:
    """A world: the table, the puck, the robots and the rules."""

    name: str = "unnamed"
    robots: list[RobotConfig] = dataclasses.field(default_factory=lambda: [RobotConfig()])
    table: TableConfig = dataclasses.field(default_factory=TableConfig)
    puck: PuckPhysicsConfig = dataclasses.field(default_factory=PuckPhysicsConfig)
    referee: RefereeConfig = dataclasses.field(default_factory=RefereeConfig)
    time_step: float = 0.001
    """Physics step of the MultibodyPlant [s]."""
    control_period: float = 0.02
    """Command period [s]; must be a whole number of physics steps."""
    discrete_contact_approximation: str = "lagged"
    """The plant's discrete solver (``lagged`` or ``sap``); the world has no plant contacts."""
    gravity_compensation: str = "perfect"
    """``perfect``: no gravity on the robots (a perfect compensation). ``challenge``: the iiwa's
    mallet feels gravity, as the challenge's controller leaves the mallet out of its gravity model
    (its arm sits about 2.5 mm low, SPEC section 2)."""

    def validate(self):
        """Checks every value; raises ScenarioError naming the first bad field. Returns self."""

        def bad(field: str, message: str) -> None:
            raise ScenarioError(f"scenario {self.name!r}: {field}: {message}")

        def positive(field: str, value: float) -> None:
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                bad(field, f"must be a positive finite number, got {value!r}")

        def in_range(field: str, value: float, lo: float, hi: float) -> None:
            if not (isinstance(value, (int, float)) and lo <= value <= hi):
                bad(field, f"must be in [{lo}, {hi}], got {value!r}")

        def interval(field: str, value: list[float], lo: float) -> None:
            if len(value) != 2 or not all(math.isfinite(v) for v in value) or not lo <= value[0] <= value[1]:
                bad(field, f"must be [low, high] with {lo} <= low <= high, got {value!r}")

        if not self.robots:
            bad("robots", "at least one robot is required")
        if len(self.robots) > 2:
            bad("robots", f"at most two robots (one per side), got {len(self.robots)}")
        sides = []
        for i, robot in enumerate(self.robots):
            field = f"robots[{i}]"
            if robot.kind not in ROBOT_SPECS:
                bad(f"{field}.kind", f"{robot.kind!r} is not one of {sorted(ROBOT_SPECS)}")
            if robot.side not in SIDES:
                bad(f"{field}.side", f"{robot.side!r} is not one of {list(SIDES)}")
            if robot.side in sides:
                bad(f"{field}.side", f"two robots on the {robot.side!r} side")
            sides.append(robot.side)
            n = ROBOT_SPECS[robot.kind].num_joints
            for gain in ("kp", "kd"):
                values = getattr(robot, gain)
                if values is not None:
                    if len(values) != n:
                        bad(f"{field}.{gain}", f"needs {n} values for a {robot.kind}, got {len(values)}")
                    if not all(math.isfinite(v) and v >= 0 for v in values):
                        bad(f"{field}.{gain}", f"must be finite and >= 0, got {values}")
            if robot.mallet_friction is not None:
                in_range(f"{field}.mallet_friction", robot.mallet_friction, 0.0, 10.0)

        t = self.table
        positive("table.length", t.length)
        positive("table.width", t.width)
        positive("table.puck_radius", t.puck_radius)
        in_range("table.goal_width", t.goal_width, 2 * t.puck_radius, t.width)

        p = self.puck
        in_range("puck.rim_restitution", p.rim_restitution, 0.0, 1.0)
        in_range("puck.rim_tangential_ratio", p.rim_tangential_ratio, 0.0, 1.0)
        in_range("puck.mallet_restitution", p.mallet_restitution, 0.0, 1.0)
        try:
            p.impact_law().validate(prefix="puck.")
        except ValueError as e:
            field, _, message = str(e).partition(": ")
            bad(field, message)
        in_range("puck.linear_damping", p.linear_damping, 0.0, 1.0)
        in_range("puck.yaw_damping", p.yaw_damping, 0.0, 1.0)

        r = self.referee
        positive("referee.fault_time", r.fault_time)
        in_range("referee.neutral_zone", r.neutral_zone, 0.0, t.length / 2)
        in_range("referee.stall_speed", r.stall_speed, 0.0, 10.0)
        if not (isinstance(r.faults_per_point, int) and r.faults_per_point >= 1):
            bad("referee.faults_per_point", f"must be an integer >= 1, got {r.faults_per_point!r}")
        interval("referee.serve_x", r.serve_x, 0.0)
        if r.serve_x[1] > t.length / 2 - t.puck_radius:
            bad("referee.serve_x", f"upper bound {r.serve_x[1]} puts the puck into the rim")
        in_range("referee.serve_y", r.serve_y, 0.0, t.width / 2 - t.puck_radius)
        interval("referee.serve_speed", r.serve_speed, 0.0)
        if r.first_serve not in ("random",) + SIDES:
            bad("referee.first_serve", f"{r.first_serve!r} is not one of ['random', 'home', 'away']")

        positive("time_step", self.time_step)
        positive("control_period", self.control_period)
        steps = self.control_period / self.time_step
        if abs(steps - round(steps)) > 1e-9 or round(steps) < 1:
            bad("control_period", f"{self.control_period} is not a whole number of time_step {self.time_step}")
        if self.gravity_compensation not in ("perfect", "challenge"):
            bad("gravity_compensation", f"{self.gravity_compensation!r} is not one of perfect, challenge")
        if self.discrete_contact_approximation not in ("lagged", "sap", "similar"):
            bad(
                "discrete_contact_approximation",
                f"{self.discrete_contact_approximation!r} is not one of lagged, sap, similar",
            )
        return self

    @property
    def steps_per_control(self) -> int:
        return int(round(self.control_period / self.time_step))


def scenario_names() -> list[str]:
    return sorted(p.name[: -len(".yaml")] for p in SCENARIO_DIR.glob("*.yaml"))


def _check_yaml(data, schema, where: str) -> None:
    """Walks parsed YAML against a dataclass schema; raises ScenarioError naming the first bad key.

    ``yaml_load_typed`` rejects the same documents, but its messages do not say where the bad key is.
    """
    if data is None:
        return
    if dataclasses.is_dataclass(schema):
        if not isinstance(data, dict):
            raise ScenarioError(f"{where or 'scenario'}: expected a mapping, got {data!r}")
        hints = typing.get_type_hints(schema)
        for key, value in data.items():
            if key not in hints:
                raise ScenarioError(f"{where + '.' if where else ''}{key}: unknown key; known keys are {sorted(hints)}")
            _check_yaml(value, hints[key], f"{where + '.' if where else ''}{key}")
        return
    origin = typing.get_origin(schema)
    args = typing.get_args(schema)
    if origin in (typing.Union, types.UnionType):
        if data is None and type(None) in args:
            return
        (schema,) = [a for a in args if a is not type(None)]
        _check_yaml(data, schema, where)
        return
    if origin is list:
        if not isinstance(data, list):
            raise ScenarioError(f"{where}: expected a list, got {data!r}")
        for i, item in enumerate(data):
            _check_yaml(item, args[0], f"{where}[{i}]")
        return
    expected = {float: (int, float), int: (int,), bool: (bool,), str: (str,)}.get(schema)
    if expected and (not isinstance(data, expected) or (schema is not bool and isinstance(data, bool))):
        raise ScenarioError(f"{where}: expected {schema.__name__}, got {data!r}")


def load_scenario(name_or_path: str | Path, overrides: str | None = None) -> Scenario:
    """Loads a shipped scenario by name, or a YAML file by path, then applies YAML ``overrides``.

    Raises ScenarioError for an unknown name, a missing file, an unknown key or a bad value.
    """
    path = Path(name_or_path)
    if path.suffix not in (".yaml", ".yml"):
        candidate = SCENARIO_DIR / f"{name_or_path}.yaml"
        if not candidate.exists():
            raise ScenarioError(
                f"unknown scenario {str(name_or_path)!r}; shipped scenarios are {scenario_names()} "
                "(or pass the path of a .yaml file)"
            )
        path = candidate
    elif not path.exists():
        raise ScenarioError(f"scenario file {str(path)!r} does not exist")
    sources = [(f"scenario file {str(path)!r}", path.read_text())]
    if overrides:
        sources.append(("scenario overrides", overrides))
    scenario = None
    for label, text in sources:
        try:
            data = yaml.safe_load(text)
            _check_yaml(data, Scenario, "")
            scenario = yaml_load_typed(schema=Scenario, data=text, defaults=scenario or Scenario())
        except ScenarioError as e:
            raise ScenarioError(f"{label}: {e}") from None
        except (yaml.YAMLError, RuntimeError, TypeError, ValueError, AssertionError) as e:
            raise ScenarioError(f"{label}: {e}") from None
    if scenario.name == "unnamed":
        scenario.name = path.stem
    return scenario.validate()
