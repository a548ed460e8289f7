"""Models against SPEC sections 2-3: kinematics, masses, limits, damping; robot frames."""

import dataclasses

import numpy as np
import pytest
from conftest import EeKinematics, make_sim

from airhockey.diagrams.robots import robot_spec
from airhockey.diagrams.scenario import PuckPhysicsConfig, RefereeConfig, TableConfig
from airhockey.systems.puck_impacts import ImpactLaw
from airhockey.systems.referee import RefereeRules
from airhockey.systems.table_geometry import TableGeometry


@pytest.fixture(scope="module")
def two_iiwas():
    return make_sim("iiwa_vs_iiwa")


@pytest.mark.parametrize("side", ["home", "away"])
def test_iiwa_home_pose_matches_spec(two_iiwas, side):
    world = two_iiwas.world
    robot = world.robot(side)
    kin = EeKinematics(world, side)
    assert np.allclose(kin.position_R(robot.q_home), [0.65, 0.0, 0.1645], atol=5e-4)
    plant, context = world.plant, kin.context

    def z_in_R(body):
        p = plant.GetBodyByName(body, robot.model_instance).EvalPoseInWorld(context).translation()
        return robot.frame.point_to_robot(p)[2]

    assert z_in_R("iiwa_link_4") == pytest.approx(0.772, abs=1e-3)  # elbow
    assert z_in_R("iiwa_link_7") == pytest.approx(0.671, abs=1e-3)  # wrist
    # The tool is tilted 30 deg from vertical at home; the mallet hangs vertically.
    X_L7 = plant.GetBodyByName("iiwa_link_7", robot.model_instance).EvalPoseInWorld(context)
    tool_axis = X_L7.rotation().matrix()[:, 2]
    assert np.degrees(np.arccos(-tool_axis[2])) == pytest.approx(30.0, abs=0.1)
    mallet = plant.GetBodyByName("mallet", plant.GetModelInstanceByName(f"{side}_mallet::mallet"))
    assert np.allclose(mallet.EvalPoseInWorld(context).rotation().matrix()[:, 2], [0, 0, 1], atol=1e-4)


def test_planar_home_pose_matches_spec():
    world = make_sim("planar").world
    robot = world.robot("home")
    assert np.allclose(EeKinematics(world, "home").position_R(robot.q_home), [0.65, 0.0, 0.1], atol=5e-4)


def test_iiwa_masses_limits_and_damping(two_iiwas):
    world = two_iiwas.world
    plant, robot = world.plant, world.robot("home")
    masses = [plant.GetBodyByName(f"iiwa_link_{i}", robot.model_instance).default_mass() for i in range(8)]
    assert masses == [5.69, 8.24, 6.36, 4.04, 3.64, 2.58, 2.76, 1.29]
    assert np.allclose(robot.q_max, [2.96706, 2.0944, 2.96706, 2.0944, 2.96706, 2.0944, 3.05433])
    assert np.allclose(robot.q_min, -robot.q_max)
    assert np.allclose(robot.v_max, [1.4835, 1.4835, 1.7453, 1.3090, 2.2689, 2.3562, 2.3562])
    assert np.allclose(robot.tau_max, [320, 320, 176, 176, 110, 40, 40])
    spec = robot_spec("iiwa")
    joints = [plant.GetJointByName(n, robot.model_instance) for n in spec.joint_names]
    model_damping = np.array([0.330, 0.212, 0.1, 0.219, 0.186, 0.1, 0.1])
    # The plant's joint damping is the model's plus the tracking Kd (implicit D term).
    assert np.allclose([j.default_damping() for j in joints], model_damping + spec.kd)
    mallet = plant.GetBodyByName("mallet", plant.GetModelInstanceByName("home_mallet::mallet"))
    assert mallet.default_mass() == pytest.approx(0.283)


def test_planar_limits():
    robot = make_sim("planar").world.robot("home")
    assert np.allclose(robot.q_max, [2.96706, 1.8, 2.0944])
    assert np.allclose(robot.v_max, [1.5708, 1.5708, 2.0944])
    assert np.allclose(robot.tau_max, [100, 50, 30])


def test_puck_model(two_iiwas):
    plant = two_iiwas.world.plant
    puck = plant.GetBodyByName("puck")
    assert puck.default_mass() == pytest.approx(0.010)
    assert puck.default_rotational_inertia().get_moments()[2] == pytest.approx(5e-6)
    assert np.allclose(plant.GetJointByName("puck_planar").default_damping_vector(), [0.005, 0.005, 2e-6])


def test_robots_are_gravity_free_and_bases_where_spec_says(two_iiwas):
    world = two_iiwas.world
    plant = world.plant
    context = plant.CreateDefaultContext()
    for side, robot in world.robots.items():
        base = plant.GetBodyByName("iiwa_link_0", robot.model_instance).EvalPoseInWorld(context)
        expected_x = -1.51 if side == "home" else 1.51
        assert np.allclose(base.translation(), [expected_x, 0, -0.1])
        assert not plant.is_gravity_enabled(robot.model_instance)
    # A robot commanded to hold a bent pose stays there: no gravity sag.
    sim = two_iiwas
    for _ in range(50):
        sim.step()
    for side, robot in world.robots.items():
        assert np.allclose(world.robot_state(sim.context, side)[:7], robot.q_home, atol=1e-6)


def test_scenario_sections_take_their_fields_and_defaults_from_the_systems():
    """One source per parameter: the YAML-facing configs take the systems' own dataclasses' fields."""
    law = {f.name: f.default for f in dataclasses.fields(ImpactLaw)}
    puck = PuckPhysicsConfig()
    assert {name: getattr(puck, name) for name in law} == law
    assert [f.name for f in dataclasses.fields(PuckPhysicsConfig)] == [
        *law,
        "linear_damping",
        "yaw_damping",
        "gate_contacts",
    ]
    assert puck.impact_law() == ImpactLaw()
    assert TableConfig().geometry() == TableGeometry()
    rules = RefereeRules()
    assert RefereeConfig().rules(rules.table) == rules
    assert {f.name for f in dataclasses.fields(RefereeConfig)} == {f.name for f in dataclasses.fields(RefereeRules)} - {
        "table"
    }
