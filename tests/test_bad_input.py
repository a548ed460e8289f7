"""Bad input fails loudly, with a message that says what is wrong."""

import numpy as np
import pytest
from conftest import make_sim

from airhockey.diagrams.cli import main
from airhockey.diagrams.scenario import Scenario, ScenarioError, load_scenario


@pytest.fixture(scope="module")
def sim():
    return make_sim("iiwa")


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_command_is_rejected(sim, bad):
    command = sim.world.robot("home").hold_home_command
    command[3] = bad
    with pytest.raises(ValueError, match="non-finite"):
        sim.step({"home": command})


@pytest.mark.parametrize("shape", [(7,), (2, 3), (15,), (3, 7)])
def test_wrong_command_shape_is_rejected(sim, shape):
    with pytest.raises(ValueError, match=r"shape \(2, 7\) or \(14,\)"):
        sim.step({"home": np.zeros(shape)})


def test_command_as_2_by_n_is_accepted(sim):
    robot = sim.world.robot("home")
    sim.step({"home": np.stack([robot.q_home, np.zeros(7)])})


def test_command_for_a_missing_robot_is_rejected(sim):
    with pytest.raises(ValueError, match="no robot on side 'away'"):
        sim.step({"away": np.zeros(14)})


def test_unknown_scenario_key_names_the_key():
    with pytest.raises(ScenarioError, match=r"robots\[0\]\.sidee: unknown key"):
        load_scenario("iiwa", "robots: [{kind: iiwa, sidee: home}]")
    with pytest.raises(ScenarioError, match=r"puck\.restitution: unknown key"):
        load_scenario("iiwa", "puck: {restitution: 0.5}")


def test_unknown_key_in_a_scenario_file(tmp_path):
    path = tmp_path / "mine.yaml"
    path.write_text("name: mine\nrobots:\n  - kind: planar\n    side: home\nreferee: {fault_tme: 3}\n")
    with pytest.raises(ScenarioError, match=r"mine\.yaml.*referee\.fault_tme: unknown key"):
        load_scenario(path)


@pytest.mark.parametrize(
    "override,message",
    [
        ("puck: {rim_restitution: 1.5}", r"puck\.rim_restitution: must be in \[0.0, 1.0\]"),
        ("robots: [{kind: kuka}]", r"robots\[0\]\.kind: 'kuka' is not one of"),
        ("robots: [{kind: iiwa}, {kind: iiwa}]", r"robots\[1\]\.side: two robots on the 'home' side"),
        ("robots: [{kind: iiwa, kp: [1, 2]}]", r"robots\[0\]\.kp: needs 7 values"),
        ("time_step: abc", r"time_step: expected float"),
        ("control_period: 0.0215", r"control_period: .* is not a whole number"),
        ("referee: {serve_x: [0.7, 0.2]}", r"referee\.serve_x: must be \[low, high\]"),
        ("puck: {gate_contacts: 1}", r"puck\.gate_contacts: expected bool"),
        ("puck: {rim_slow_speed: 4.0}", r"puck\.rim_slow_speed: must be below rim_fast_speed"),
        ("puck: {rim_friction: -1.0}", r"puck\.rim_friction: must be a finite number >= 0"),
        ("puck: {mallet_restitution_drop: 0.5}", r"puck\.mallet_restitution_drop: must not exceed mallet_restitution"),
        ("puck: {contact_time: 0.5}", r"puck\.contact_time: must be in \[0, 0.1\]"),
        ("puck: {rim_spin_ratio: 0.3}", r"puck\.rim_spin_ratio: unknown key"),
        ("gravity_compensation: none", r"gravity_compensation: 'none' is not one of perfect, challenge"),
    ],
)
def test_bad_scenario_value_names_the_field(override, message):
    with pytest.raises(ScenarioError, match=message):
        load_scenario("iiwa", override)


def test_unknown_scenario_name_lists_the_shipped_ones():
    with pytest.raises(ScenarioError, match=r"unknown scenario 'iiwa_vs_kuka'.*'iiwa', 'iiwa_vs_iiwa', 'planar'"):
        load_scenario("iiwa_vs_kuka")
    with pytest.raises(ScenarioError, match="does not exist"):
        load_scenario("/nonexistent/x.yaml")


def test_cli_reports_bad_scenario_and_exits_2(capsys):
    assert main(["simulate", "--scenario", "nope", "--duration", "0.1"]) == 2
    assert "unknown scenario 'nope'" in capsys.readouterr().err
    assert main(["simulate", "--scenario", "planar", "--override", "puck: {e: 1}", "--duration", "0.1"]) == 2
    assert "puck.e: unknown key" in capsys.readouterr().err


def test_cli_rejects_bad_duration(capsys):
    assert main(["simulate", "--scenario", "planar", "--duration", "-1"]) == 2
    assert "duration must be a positive" in capsys.readouterr().err
    assert main(["simulate", "--scenario", "planar", "--duration", "0.01"]) == 2
    assert "at least one control period" in capsys.readouterr().err


def test_cli_rejects_a_bad_fixed_agent_step(capsys):
    for bad in ("0", "-1", "nan"):
        assert main(["evaluate", "--task", "hit", "--episodes", "1", "--fixed-step-ms", bad]) == 2
        assert "--fixed-step-ms must be a positive number of milliseconds" in capsys.readouterr().err


def test_cli_rejects_empty_benchmarks(capsys):
    assert main(["bench", "--scenarios", "planar", "--steps", "0"]) == 2
    assert "steps >= 1" in capsys.readouterr().err


def test_bad_seed_is_rejected(sim):
    with pytest.raises(ValueError, match="seed must be an integer"):
        sim.reset(-1)


def test_scenario_defaults_validate():
    assert Scenario().validate().robots[0].kind == "iiwa"


def test_non_finite_command_through_the_port_stops_the_simulation():
    sim = make_sim("planar")
    sim.world.diagram.GetInputPort("home_command").FixValue(sim.context, np.full(6, np.nan))
    with pytest.raises(Exception, match="home_command_interpolator: command has non-finite entries"):
        sim.simulator.AdvanceTo(0.02)
