"""The skills in the running diagram (SkillRig: world, chain, skill, layer), and their pieces."""

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
from conftest import play_the_game_agent

from airhockey.diagrams.harness.skill_rig import MakeSkillRig
from airhockey.diagrams.hierarchical_agent import GAME_DIFF_IK, GAME_SKILLS
from airhockey.diagrams.scenario import load_scenario
from airhockey.diagrams.skills import SKILLS_DIFF_IK, MakeSkill, SkillConfigs
from airhockey.systems.defend_skill import DefendSkill
from airhockey.systems.diff_ik_constraint_layer import DiffIkConstraintLayer
from airhockey.systems.hit_skill import STRIKE, WAIT, HitConfig, HitSkill
from airhockey.systems.noise_injector import NoiseModel
from airhockey.systems.observation_builder import agent_state_bounds, scale_agent_state
from airhockey.systems.policy_network import PolicyNetwork
from airhockey.systems.prepare_skill import PrepareConfig
from airhockey.systems.return_home_skill import ReturnHomeConfig
from airhockey.systems.skill import Skill

HIT_WIDTH = 0.519 - 0.03165 - 2 * 0.04815


def game_diff_ik_at_skills_acceleration():
    """The game agent's DiffIK with the ee turning at the skills' 8 m/s^2 instead of its 10."""
    return dataclasses.replace(GAME_DIFF_IK, max_ee_acceleration=SKILLS_DIFF_IK.max_ee_acceleration)


def run_until(rig, steps, stop):
    for k in range(steps):
        rig.simulation.step()
        if stop():
            return k
    return steps


def play_task_episode(world, sim, chain, agent, episodes, k):
    """One harness episode (``RunTaskEpisode``, world seed 0, agent step fixed at 1 ms): its record
    and where the puck ended (T x, y)."""
    from airhockey.diagrams.harness.evaluation import RunTaskEpisode

    ends = []
    record = RunTaskEpisode(
        sim,
        chain,
        agent,
        episodes,
        k,
        0,
        fixed_step_time=1e-3,
        on_step=lambda step, context: ends.append(world.puck_state(context)[:2].copy()),
    )
    return record, ends[-1]


def assert_prepare_outcomes(starts, cases):
    """Plays the prepare task's agent (noise off, the shipped tuning off) from each puck start at
    rest (T x, y) with each ``(PrepareConfig, expected success)`` of ``cases``; a failure must be
    the puck pinned at our end wall (the puck centre's limit, x_T -0.942)."""
    import dataclasses

    from airhockey.diagrams.agent_chain import MakeNoisyWorld
    from airhockey.diagrams.harness.task_episodes import TaskEpisodes, TaskStart
    from airhockey.diagrams.hierarchical_agent import HierarchicalAgent, HierarchicalAgentConfig
    from airhockey.diagrams.world import WorldSimulation

    class FixedStarts(TaskEpisodes):
        def start(self, k):
            return TaskStart(np.array([*starts[k], 0.0, 0.0, 0.0, 0.0]))

    world, chains = MakeNoisyWorld(load_scenario("iiwa"), NoiseModel.off())
    sim = WorldSimulation(world, seed=0)
    episodes = FixedStarts("prepare", "iiwa", 0)
    for prepare, expected in cases:
        config = HierarchicalAgentConfig.for_task("prepare")
        config = dataclasses.replace(
            config, skills=dataclasses.replace(config.skills, prepare=prepare, use_shipped_theta=False)
        )
        agent = HierarchicalAgent("iiwa", world.control_period, config)
        for k in range(len(starts)):
            record, end = play_task_episode(world, sim, chains["home"], agent, episodes, k)
            assert record["success"] == expected, (prepare, k, end)
            if not expected:
                assert end[0] < -0.93, (prepare, k, end)


def defend_task_agent_with_catch(intercept, early_start: bool = True):
    """A factory of the defend task's agent whose defend skill runs the catch (no policy) with
    ``intercept``, for ``Evaluate``; ``early_start`` off: SPEC section 11's switcher order (as in
    the whole agent), defend starting once the puck is past R x 1.36."""
    import dataclasses

    from airhockey.diagrams.hierarchical_agent import HierarchicalAgent, HierarchicalAgentConfig
    from airhockey.systems.defend_skill import DefendConfig

    config = HierarchicalAgentConfig.for_task("defend")
    config = dataclasses.replace(
        config, rules=dataclasses.replace(config.rules, fast_approach_beyond_home_x=early_start)
    )
    skills = dataclasses.replace(
        config.skills, defend=DefendConfig(intercept=intercept), policies={**config.skills.policies, "defend": None}
    )
    return lambda kind: HierarchicalAgent(kind, 0.02, dataclasses.replace(config, skills=skills))


@pytest.mark.slow
def test_hit_scores_from_rest_with_the_default_theta():
    """SPEC section 7 hit starts (puck at rest, noise off): at least 60 % of 50 seeded episodes score."""
    rig = MakeSkillRig(load_scenario("iiwa"), "hit", noise=NoiseModel.off())
    world = rig.world
    rng = np.random.default_rng(2024)
    goals = 0
    for episode in range(50):
        x, y = rng.uniform(-0.7, -0.2), rng.uniform(-HIT_WIDTH, HIT_WIDTH)
        rig.reset(episode, puck_state=[x, y, 0, 0, 0, 0])
        status = lambda: world.referee_status(rig.simulation.context)
        puck = lambda: world.puck_state(rig.simulation.context)
        run_until(
            rig, 500, lambda: status()["goals_home"] > 0 or status()["serves"] > 1 or (puck()[0] > 0 and puck()[3] < 0)
        )
        goals += status()["goals_home"] > 0
    assert goals >= 30, goals


def test_hit_correction_is_zero_behind_the_puck_on_the_goal_line():
    skill = HitSkill(7, 0.04815, 0.02)
    puck = np.array([1.0, 0.2])
    goal = np.array(HitConfig().goal)
    behind = math.atan2(*(puck - goal)[::-1])  # the direction from the puck away from the goal
    correction, _ = skill.correction(puck, behind)
    assert correction == pytest.approx(0.0, abs=1e-9)
    correction, direction = skill.correction(puck, behind + math.radians(30))
    assert correction == pytest.approx(30.0) and direction == -1.0


@pytest.mark.parametrize("approach_deg", [-25.0, -10.0, 0.0, 15.0, 30.0])
def test_hit_aim_sends_a_resting_puck_at_the_goal_through_the_world_impact_law(approach_deg):
    """With the iiwa's sticking mallet (mu = 1) a strike off the goal line turns the puck toward the
    mallet's motion; the aimed contact normal cancels that. Checked with the world's own impact law
    (PuckImpacts.resolve) for a mallet moving at 1 m/s from ``approach_deg`` off the goal line."""
    from airhockey.diagrams.world import MakeWorld
    from airhockey.systems.robot_frame import BASE_X

    world = MakeWorld(load_scenario("iiwa"))
    impacts = world.puck_impacts
    mallet = impacts._mallets[0]
    assert mallet.friction == 1.0
    skill = HitSkill(7, mallet.radius, 0.02, mallet_friction=mallet.friction)
    puck_R = np.array([BASE_X - 0.5, 0.25])
    goal_dir = np.asarray(HitConfig().goal) - puck_R
    goal_angle = math.atan2(goal_dir[1], goal_dir[0])
    a = goal_angle + math.radians(approach_deg)
    approach = np.array([math.cos(a), math.sin(a)])
    contact = 0.03165 + mallet.radius

    def outgoing_heading(n):
        # The mallet touching the puck along n, moving at 1 m/s along ``approach`` (T = R - BASE_X).
        puck_T = puck_R - np.array([BASE_X, 0.0])
        state = np.array([puck_T[0], puck_T[1], 0.0, 0.0, 0.0, 0.0])
        v, _, hit = impacts.resolve(
            state, [(mallet, puck_T - n * (contact - 1e-4), approach)], impacts.parameter_vector()
        )
        assert hit
        return math.degrees(math.remainder(math.atan2(v[1], v[0]) - goal_angle, 2 * math.pi))

    ee = puck_R - contact * goal_dir / np.linalg.norm(goal_dir) - 0.3 * approach
    n = skill.strike_normal(puck_R, ee, approach)
    plain = goal_dir / np.linalg.norm(goal_dir)
    aimed, unaimed = outgoing_heading(n), outgoing_heading(plain)
    # Measured: -0.12 / -0.13 / 0.0 / 0.17 / -0.03 deg aimed against -4.7 / -1.7 / 0.0 / 2.6 / 6.0 deg.
    assert abs(aimed) < 1.0
    assert abs(aimed) <= 0.15 * abs(unaimed) + 1e-9
    if abs(approach_deg) >= 15:  # without the aim the puck would leave degrees off
        assert abs(unaimed) > 2.0


@pytest.mark.parametrize("v_puck", [(-0.4, 0.0), (-0.3, 0.1), (-0.25, -0.12), (0.2, 0.1)])
def test_hit_meeting_normal_sends_a_moving_puck_at_the_goal_through_the_world_impact_law(v_puck):
    """The meeting strike's contact normal accounts for the puck's own velocity: with the mallet
    moving along it at the assumed strike speed, the world's impact law (PuckImpacts.resolve)
    sends the puck at the goal; the plain goal direction would not for a puck moving across it."""
    from airhockey.diagrams.world import MakeWorld
    from airhockey.systems.robot_frame import BASE_X

    world = MakeWorld(load_scenario("iiwa"))
    impacts = world.puck_impacts
    mallet = impacts._mallets[0]
    config = HitConfig(puck_damping_rate=0.0, meet_max_lateral=1.0)
    skill = HitSkill(7, mallet.radius, 0.02, config, mallet_friction=mallet.friction)
    puck_R = np.array([BASE_X - 0.5, 0.15])
    s = np.zeros(skill.view.size)
    s[0:2], s[2:4] = puck_R, v_puck
    point, n = skill.meet_plan(s, 0.3)
    assert np.allclose(point, puck_R + 0.3 * np.asarray(v_puck))
    goal_dir = np.asarray(config.goal) - point
    goal_angle = math.atan2(goal_dir[1], goal_dir[0])
    contact = 0.03165 + mallet.radius

    def outgoing_heading(normal):
        p_T = point - np.array([BASE_X, 0.0])
        state = np.array([p_T[0], p_T[1], 0.0, v_puck[0], v_puck[1], 0.0])
        v, _, hit = impacts.resolve(
            state,
            [(mallet, p_T - normal * (contact - 1e-4), config.strike_speed * normal)],
            impacts.parameter_vector(linear_damping=0.0),
        )
        assert hit
        return math.degrees(math.remainder(math.atan2(v[1], v[0]) - goal_angle, 2 * math.pi))

    aimed, plain = outgoing_heading(n), outgoing_heading(goal_dir / np.linalg.norm(goal_dir))
    assert abs(aimed) < 0.5, (aimed, plain)
    if abs(v_puck[1]) >= 0.1:
        assert abs(plain) > 1.0 and abs(aimed) < 0.3 * abs(plain), (aimed, plain)


@pytest.mark.parametrize("puck", [(-0.45, 0.05, -0.35, 0.0), (-0.5, 0.18, -0.34, 0.1), (-0.4, -0.25, -0.3, 0.05)])
def test_hit_meets_an_approaching_puck_and_scores(puck):
    """A puck sliding toward our end at 0.3-0.35 m/s (noise off): the skill waits on its path,
    strikes, and the puck goes into the opponent's goal."""
    rig = MakeSkillRig(load_scenario("iiwa"), "hit", noise=NoiseModel.off())
    x, y, vx, vy = puck
    rig.reset(0, puck_state=[x, y, 0.0, vx, vy, 0.0])
    phases = []
    memory = lambda: rig.skill.memory(rig.skill.GetMyContextFromRoot(rig.simulation.context))
    goal = lambda: rig.world.referee_status(rig.simulation.context)["goals_home"] > 0
    run_until(rig, 250, lambda: phases.append(int(memory()[0])) or goal())
    assert WAIT in phases and STRIKE in phases
    assert goal()


def test_the_skills_speed_headroom_strikes_faster_without_violations():
    """The ee skills' DiffIK (SKILLS_DIFF_IK, the agent's and the rig's) lets a strike on a resting
    puck leave faster than the layer's default headroom does, with no constraint violated."""
    from airhockey.diagrams.hierarchical_agent import HierarchicalAgentConfig
    from airhockey.diagrams.skills import SKILLS_DIFF_IK
    from airhockey.systems.diff_ik_constraint_layer import DiffIkConfig

    assert HierarchicalAgentConfig.for_task("hit").diff_ik == SKILLS_DIFF_IK
    shots = {}
    for name, ik in (("skills", SKILLS_DIFF_IK), ("default", DiffIkConfig())):
        rig = MakeSkillRig(load_scenario("iiwa"), "hit", noise=NoiseModel.off(), diff_ik=ik)
        rig.reset(0, puck_state=[-0.45, 0.1, 0.0, 0.0, 0.0, 0.0])
        speeds = []
        run_until(
            rig, 120, lambda: speeds.append(np.hypot(*rig.world.puck_state(rig.simulation.context)[3:5])) or False
        )
        shots[name] = max(speeds)
        report = rig.chain.constraint_report(rig.simulation.context)
        assert not any(report.violated.values()), (name, report.violated)
    assert shots["skills"] > shots["default"] + 0.1, shots


def test_hit_run_up_takes_the_room_behind_the_puck_up_to_max_run():
    """With ``max_run`` the ee circles as far off the puck as the ee box leaves room along the
    aim: the whole run in the open, less near our end wall or a long rim, never under
    circle_clearance; without it, circle_clearance everywhere."""
    from airhockey.systems.robot_frame import BASE_X

    fixed = HitSkill(7, 0.04815, 0.02, HitConfig(max_run=None))
    skill = HitSkill(7, 0.04815, 0.02)
    assert skill.config.max_run == 0.15
    contact = 0.03165 + 0.04815
    x_min = BASE_X - 0.974 + 0.04815 + 0.01
    open_puck = np.array([BASE_X - 0.45, 0.0])
    assert fixed.clearance(open_puck) == 0.06
    assert skill.clearance(open_puck) == pytest.approx(0.15)
    near_end = np.array([x_min + contact + 0.10, 0.0])  # 10 cm of room behind it, straight at the goal
    assert skill.clearance(near_end) == pytest.approx(0.10)
    assert skill.clearance(np.array([x_min + contact + 0.02, 0.0])) == pytest.approx(0.06)
    # a puck off the centre line: the room runs along the aim, back toward the rim on its side
    side = np.array([BASE_X - 0.45, 0.40])
    room = skill.clearance(side)
    assert 0.06 <= room < 0.15
    back = side - (skill._aim - side) / np.linalg.norm(skill._aim - side) * (contact + room)
    assert back[1] == pytest.approx(0.519 - 0.04815 - 0.01)
    with pytest.raises(ValueError, match="max_run"):
        HitConfig(max_run=-0.1)


def test_hit_theta_is_validated():
    with pytest.raises(ValueError, match="4 finite numbers"):
        HitConfig(theta=(1.0, 2.0, 3.0))
    with pytest.raises(ValueError, match="tilt_deg"):
        PrepareConfig(tilt_deg=95.0)
    with pytest.raises(ValueError, match="strike_speed"):
        HitConfig(strike_speed=0.0)
    with pytest.raises(ValueError, match="meet_max_lateral"):
        HitConfig(meet_max_lateral=float("nan"))
    with pytest.raises(ValueError, match="meet_times"):
        HitConfig(meet_times=(0.1, 0.5))  # 0.1 s is before the strike starts
    with pytest.raises(ValueError, match="meet_line_x"):
        HitConfig(meet_line_x=1.6)
    with pytest.raises(ValueError, match="head_on_strike_run"):
        HitConfig(head_on_strike_run=-0.01)
    with pytest.raises(ValueError, match="head_on_strike_lead"):
        HitConfig(head_on_strike_lead=0.0)
    with pytest.raises(ValueError, match="min_adjust_steps"):
        HitConfig(min_adjust_steps=-1)
    with pytest.raises(ValueError, match="min_adjust_speed"):
        HitConfig(min_adjust_speed=float("inf"))
    with pytest.raises(ValueError, match="brake_speed"):
        HitConfig(brake_speed=-0.1)
    with pytest.raises(ValueError, match="brake_max_steps"):
        HitConfig(brake_max_steps=-1)
    HitConfig(head_on_strike_run=None, brake_speed=None)  # the head-on strike and the brake off


@pytest.mark.slow
@pytest.mark.parametrize("start", [(-0.64, -0.45), (-0.49, -0.45), (-0.82, 0.36)])
def test_prepare_moves_a_wall_puck_into_the_success_region(start):
    """SPEC section 7: -0.8 < x <= -0.2, |y| < 0.39105, x_dot < 0.1, without crossing the midline,
    with one push (the skill alone; a back-band puck deeper than (-0.82, 0.36) comes back from
    the end wall into the mallet held at its retreat point, and the task's agent, which goes on
    from there, is tested below)."""
    rig = MakeSkillRig(load_scenario("iiwa"), "prepare", noise=NoiseModel.off())
    rig.reset(0, puck_state=[start[0], start[1], 0, 0, 0, 0])
    crossed = []

    def stop():
        p = rig.world.puck_state(rig.simulation.context)
        if abs(p[1]) < 0.01 or p[0] > 0:
            crossed.append(p.copy())
        return bool(crossed)

    run_until(rig, 500, stop)
    p = rig.world.puck_state(rig.simulation.context)
    assert not crossed, crossed
    assert -0.8 < p[0] <= -0.2 and abs(p[1]) < HIT_WIDTH and p[3] < 0.1, p
    assert rig.done()


def test_prepare_pushes_a_back_band_puck_into_the_end_wall():
    """The mallet cannot get behind a puck by our end wall: it aims from the puck's forward side
    (turned toward the puck's long wall beyond end_tilt_y), so that the push goes into the end
    wall and the rebound comes forward, leaning toward the centre."""
    from airhockey.systems.prepare_skill import PrepareSkill
    from airhockey.systems.robot_frame import BASE_X

    skill = PrepareSkill(7, 0.04815, 0.02)
    for y, aim in ((-0.2, 0.0), (0.2, 0.0), (-0.4, -15.0), (0.4, 15.0)):
        assert skill.aim_angle(np.array([BASE_X - 0.88, y])) == aim
    # out of the back band: the centre side, 10 deg toward our goal
    assert skill.aim_angle(np.array([BASE_X - 0.5, -0.3])) == 100.0
    off = PrepareSkill(7, 0.04815, 0.02, PrepareConfig(end_wall_push=False))
    assert off.aim_angle(np.array([BASE_X - 0.88, -0.2])) == 135.0
    with pytest.raises(ValueError, match="end_tilt_deg"):
        PrepareConfig(end_tilt_deg=90.0)
    with pytest.raises(ValueError, match="end_tilt_y"):
        PrepareConfig(end_tilt_y=float("nan"))


def test_the_prepare_push_runs_along_a_long_rim_only_for_a_hugging_puck_outside_the_back_band():
    """The hug tilt and the game agent's faster push along the rim hang on one predicate: a puck
    within hug_distance of a long rim, outside the back band (where the end-wall push rules)."""
    from airhockey.systems.prepare_skill import ACCELERATE, PrepareSkill
    from airhockey.systems.robot_frame import BASE_X

    config = PrepareConfig(hug_push_step=0.012)
    skill = PrepareSkill(7, 0.04815, 0.02, config)
    rim_y = 0.519 - 0.03165  # the puck centre against the left long rim
    hugging = np.array([BASE_X - 0.5, rim_y - 0.01])
    assert skill.pushes_along_rim(hugging) and skill.pushes_along_rim(hugging * [1, -1])
    assert not skill.pushes_along_rim(np.array([BASE_X - 0.5, rim_y - 0.05]))  # off the rim
    assert not skill.pushes_along_rim(np.array([BASE_X - 0.88, rim_y - 0.01]))  # back band
    assert skill.aim_angle(hugging) == 270.0 - config.hug_tilt_deg
    # the push shortens the radius by the hug step for the hugging puck, by theta's ds_push else
    for puck, step in ((hugging, config.hug_push_step), (np.array([BASE_X - 0.5, rim_y - 0.05]), config.theta[3])):
        phi = math.radians(skill.aim_angle(puck))
        memory = np.array([ACCELERATE, 0.2, phi, 0.0, 0.0, puck[0], puck[1]])
        s = np.zeros(skill.view.size)
        s[0:2] = puck
        s[skill.view._ee] = puck + 0.2 * np.array([math.cos(phi), math.sin(phi)])  # on the circle
        out, _, _ = skill.act(memory, 5, s)
        assert out[1] == pytest.approx(0.2 - step)


def test_the_prepare_push_reaches_a_corner_puck_past_the_rim_clearance():
    """A back-band puck in a corner: the push target clipped to the rim clearance stays out of the
    mallet's reach, so the clipped target is drawn in to a 1.5 cm touch. Targets the clip does
    not keep from the puck, and side pucks, keep the clip alone."""
    from airhockey.systems.prepare_skill import PrepareSkill
    from airhockey.systems.robot_frame import BASE_X

    skill = PrepareSkill(7, 0.04815, 0.02)
    contact = 0.03165 + 0.04815
    corner = np.array([BASE_X - 0.924, 0.45])
    through = corner + 0.01 * np.array([-math.cos(math.radians(15.0)), -math.sin(math.radians(15.0))])
    old = PrepareSkill(7, 0.04815, 0.02, PrepareConfig(rim_touch_depth=None)).clip_push_target(corner, through)
    assert np.linalg.norm(old - corner) > contact  # the clip alone never touches this puck
    new = skill.clip_push_target(corner, through)
    assert np.linalg.norm(new - corner) == pytest.approx(contact - 0.015)
    # the law still short of contact: the clip alone (the push's run is unchanged)
    approach = corner + (contact + 0.02) * np.array([math.cos(math.radians(15.0)), math.sin(math.radians(15.0))])
    plain_clip = np.array([max(approach[0], skill._x_min), min(approach[1], skill._y_max)])
    assert np.allclose(skill.clip_push_target(corner, approach), plain_clip)
    # a side puck by the long rim keeps the clip
    side = np.array([BASE_X - 0.5, 0.47])
    target = side + np.array([0.0, 0.01])
    assert np.allclose(skill.clip_push_target(side, target), [target[0], skill._y_max])
    with pytest.raises(ValueError, match="rim_touch_depth"):
        PrepareConfig(rim_touch_depth=-0.01)


def puck_moved_by_the_game_agent(start_xy, config, steps: int) -> float:
    """How far the game's agent (``config``) moves a puck put at rest at T ``start_xy`` in the
    single-iiwa world (noise off) in ``steps`` control steps [m]."""
    world, sim, _ = play_the_game_agent([*start_xy, 0.0, 0.0, 0.0, 0.0], config, steps)
    return float(np.linalg.norm(world.puck_state(sim.context)[:2] - np.asarray(start_xy)))


def peak_puck_speed_from_the_agent(start_xy, config, steps: int):
    """(the puck's peak speed, the constraint report) when the agent (``config``) plays a puck
    put at rest at T ``start_xy`` in the single-iiwa world (noise off) for ``steps`` steps."""
    speeds = []
    world, sim, chain = play_the_game_agent(
        [*start_xy, 0.0, 0.0, 0.0, 0.0],
        config,
        steps,
        lambda world, sim, agent: speeds.append(float(np.hypot(*world.puck_state(sim.context)[3:5]))),
    )
    return max(speeds), chain.constraint_report(sim.context)


@pytest.mark.slow
@pytest.mark.parametrize("back_corner", [(0.71, 0.30), ()])
def test_the_game_agent_keeps_a_puck_drifting_to_our_back_corner_out_of_it(back_corner):
    """A slow puck drifting along a long rim toward our end wall, T (-0.88, 0.447) at 0.06 m/s:
    hit, the clipped strike drove it into the corner, against both rims, where no push moves it
    (a 15 s fault in games). Prepared instead (``SwitcherRules.back_corner``, an option the game
    agent does not take), it is brought forward out of the back band within 10 s, with the DiffIK
    turning the ee at the skills' 8 m/s^2 (the option was measured so; at the game agent's 10 it
    left this puck at T x -0.905 after 10 s)."""
    from airhockey.diagrams.hierarchical_agent import HierarchicalAgentConfig

    config = HierarchicalAgentConfig()
    config = dataclasses.replace(config, rules=dataclasses.replace(config.rules, back_corner=back_corner))
    if back_corner:
        config = dataclasses.replace(config, diff_ik=game_diff_ik_at_skills_acceleration())
    world, sim, _ = play_the_game_agent([-0.88, 0.447, 0.0, -0.06, 0.0, 0.0], config, 500)
    x, y = world.puck_state(sim.context)[:2]
    jammed = x < -0.93 and abs(y) > 0.48
    assert jammed == (back_corner == ()), (x, y)
    if back_corner:
        assert x > -0.8, (x, y)  # out of the back band (R x 0.71)


@pytest.mark.parametrize("start", [(-0.45, 0.1), (-0.6, -0.25)])
def test_the_game_agent_s_solved_hitting_posture_strikes_faster_than_the_local_pull(start):
    """The game agent's DiffIK (GAME_DIFF_IK) pulls the arm toward a hitting posture solved at
    the contact point: a puck at rest leaves faster than with the hit task's local gradient
    pull (SKILLS_DIFF_IK), and no constraint is violated through the strike."""
    import dataclasses

    from airhockey.diagrams.hierarchical_agent import GAME_DIFF_IK, HierarchicalAgentConfig
    from airhockey.diagrams.skills import SKILLS_DIFF_IK

    game = HierarchicalAgentConfig()
    assert game.diff_ik == GAME_DIFF_IK and GAME_DIFF_IK.strike_posture_iterations["iiwa"] > 0
    local = dataclasses.replace(
        game,
        diff_ik=dataclasses.replace(GAME_DIFF_IK, strike_posture_iterations=SKILLS_DIFF_IK.strike_posture_iterations),
    )
    solved, report = peak_puck_speed_from_the_agent(start, game, 60)  # the strike and its follow-through
    pulled, _ = peak_puck_speed_from_the_agent(start, local, 60)
    assert solved > pulled + 0.1, (solved, pulled)
    assert not any(report.violated.values()), report.violated


@pytest.mark.slow
@pytest.mark.parametrize("reach", [1.36, 1.32])
def test_the_game_agent_gets_a_puck_creeping_along_a_long_rim_off_our_half(reach):
    """A puck sliding along a long rim toward the centre line at 0.2 m/s (noise off, the game's
    agent with the tuned prepare push): the push slides it on, and it stopped at T x -0.20,
    1.39 m from our base, where the mallet at the 1.32 m reach could not touch it (the 15 s
    fault). The game agent's 1.36 m reach (GAME_DIFF_IK) gets it off our half. (Its faster push
    along the rim, ``hug_push_step``, gets it off at either reach; the reach is what is tested.)"""
    import dataclasses

    from airhockey.diagrams.hierarchical_agent import HierarchicalAgentConfig
    from airhockey.systems.table_geometry import TableGeometry

    table = TableGeometry()
    config = HierarchicalAgentConfig()
    prepare = dataclasses.replace(config.skills.prepare, hug_push_step=None)
    config = dataclasses.replace(
        config,
        diff_ik=dataclasses.replace(config.diff_ik, reach=config.diff_ik.reach | {"iiwa": reach}),
        skills=dataclasses.replace(config.skills, prepare=prepare),
    )
    start = [-0.6, table.half_width - table.puck_radius, 0.0, 0.2, 0.0, 0.0]
    xs = []
    # the 15 s of the fault rule
    world, sim, _ = play_the_game_agent(start, config, 750, lambda w, s, a: xs.append(w.puck_state(s.context)[0]))
    left = max(xs) > -0.15
    assert left == (reach == HierarchicalAgentConfig().diff_ik.reach["iiwa"]), world.puck_state(sim.context)


@pytest.mark.slow
@pytest.mark.parametrize("hug_push_step", [GAME_SKILLS.prepare.hug_push_step, None])
def test_the_game_agent_pushes_a_puck_hugging_a_long_rim_across_the_centre_line(hug_push_step):
    """A puck at rest against a long rim in our back band, T (-0.876, 0.487) (noise off, the
    game's agent), as in a game that gave the 15 s fault away: the end-wall push sends it
    forward along the rim at about 0.2 m/s, and the tuned pushes that follow it leave it at
    0.1-0.2 m/s, short of the centre line, push after push. The game's faster push along the
    rim gets it across within the 15 s; the tuned push does not, with the DiffIK turning the ee at
    the skills' 8 m/s^2 (at the game agent's 10 the tuned push gets this puck across too)."""
    from airhockey.diagrams.hierarchical_agent import HierarchicalAgentConfig
    from airhockey.systems.table_geometry import TableGeometry

    table = TableGeometry()
    config = HierarchicalAgentConfig()
    prepare = dataclasses.replace(config.skills.prepare, hug_push_step=hug_push_step)
    config = dataclasses.replace(config, skills=dataclasses.replace(config.skills, prepare=prepare))
    if hug_push_step is None:
        config = dataclasses.replace(config, diff_ik=game_diff_ik_at_skills_acceleration())
    xs = []
    start = [-0.876, table.half_width - table.puck_radius, 0.0, 0.0, 0.0, 0.0]
    play_the_game_agent(start, config, 750, lambda w, s, a: xs.append(float(w.puck_state(s.context)[0])))
    # up to a serve (the puck put back at once), which the world makes once the puck stops near
    # the centre line
    served = next((k for k in range(1, len(xs)) if abs(xs[k] - xs[k - 1]) > 0.05), len(xs))
    crossed = max(xs[:served]) > 0.0
    assert crossed == (hug_push_step is not None), (served, max(xs[:served]))


def test_a_side_puck_resting_against_a_long_rim_gets_the_touch_the_clip_keeps_from_it():
    """Against a long rim the clipped push target lies farther from the puck than the contact
    distance, whatever the law wants: such a puck gets the touch, drawn in to 1.5 cm deep."""
    from airhockey.systems.prepare_skill import PrepareSkill
    from airhockey.systems.robot_frame import BASE_X
    from airhockey.systems.table_geometry import TableGeometry

    table = TableGeometry()
    contact = table.puck_radius + 0.04815
    for sign in (1.0, -1.0):
        puck = np.array([BASE_X - 0.70, sign * (table.half_width - table.puck_radius)])
        through = puck + 0.01 * np.array([-math.cos(math.radians(30.0)), -sign * math.sin(math.radians(30.0))])
        old = PrepareSkill(7, 0.04815, 0.02, PrepareConfig(side_rim_touch=False)).clip_push_target(puck, through)
        assert np.linalg.norm(old - puck) > contact
        new = PrepareSkill(7, 0.04815, 0.02).clip_push_target(puck, through)
        assert np.linalg.norm(new - puck) == pytest.approx(contact - 0.015)


@pytest.mark.parametrize("side_rim_touch", [True, False])
def test_the_game_agent_moves_a_puck_resting_against_a_long_rim_on_our_half(side_rim_touch):
    """A puck at rest against a long rim on our half (noise off, the game's agent): with the
    touch the prepare push moves it within 5 s; with the clip alone the mallet stops short of it,
    and the puck stays there until the 15 s fault."""
    import dataclasses

    from airhockey.diagrams.hierarchical_agent import HierarchicalAgentConfig
    from airhockey.systems.table_geometry import TableGeometry

    table = TableGeometry()
    config = HierarchicalAgentConfig()
    prepare = dataclasses.replace(config.skills.prepare, side_rim_touch=side_rim_touch)
    config = dataclasses.replace(config, skills=dataclasses.replace(config.skills, prepare=prepare))
    moved = puck_moved_by_the_game_agent((-0.70, table.half_width - table.puck_radius), config, 250)
    assert (moved > 0.05) == side_rim_touch, moved


@pytest.mark.parametrize("reach", [1.32, 1.25])
def test_the_game_agent_strikes_a_puck_at_rest_by_a_long_rim_near_the_centre_line(reach):
    """A puck at rest by a long rim just on our side of the centre line (R x 1.285, |y| 0.44;
    noise off, the game's agent): within the skills' DiffIK reach of 1.32 m the hit skill
    strikes it off our half; at the layer's default 1.25 m the mallet cannot get to it, and
    the puck stays until the 15 s fault."""
    import dataclasses

    from airhockey.diagrams.hierarchical_agent import HierarchicalAgentConfig

    config = HierarchicalAgentConfig()
    diff_ik = dataclasses.replace(config.diff_ik, reach=config.diff_ik.reach | {"iiwa": reach})
    moved = puck_moved_by_the_game_agent((-0.225, -0.442), dataclasses.replace(config, diff_ik=diff_ik), 200)
    assert (moved > 0.1) == (reach >= 1.32), moved


@pytest.mark.slow
def test_the_prepare_agent_brings_more_back_band_pucks_forward_with_the_end_wall_push():
    """The harness's first 16 back-band prepare episodes of seeds 0 and 1 (noise on, the prepare
    task's agent, agent step fixed at 1 ms, the shipped tuning off): 27 of 32 succeed with the
    end-wall push (the corner touch, and backing off once the puck has moved 1 cm), 16 with the
    previous push from the centre side, as it was (no touch, backing off after 2.5 cm), which
    drove such pucks into the corner. (Before the world's squeeze law, the end-wall push with
    the touch scored 22.)"""
    import dataclasses

    from airhockey.diagrams.agent_chain import MakeNoisyWorld
    from airhockey.diagrams.harness.evaluation import RunTaskEpisode
    from airhockey.diagrams.harness.task_episodes import TaskEpisodes
    from airhockey.diagrams.hierarchical_agent import HierarchicalAgent, HierarchicalAgentConfig
    from airhockey.diagrams.world import WorldSimulation

    world, chains = MakeNoisyWorld(load_scenario("iiwa"), NoiseModel())
    sim = WorldSimulation(world, seed=0)
    successes = {}
    for push in (True, False):
        config = HierarchicalAgentConfig.for_task("prepare")
        config = dataclasses.replace(
            config,
            skills=dataclasses.replace(
                config.skills,
                prepare=PrepareConfig(
                    end_wall_push=push,
                    rim_touch_depth=0.015 if push else None,
                    back_moved_distance=0.01 if push else None,
                ),
                use_shipped_theta=False,
            ),
        )
        agent = HierarchicalAgent("iiwa", world.control_period, config)
        successes[push] = 0
        for seed in (0, 1):
            episodes = TaskEpisodes("prepare", "iiwa", seed)
            back = [k for k in range(200) if episodes.start(k).puck[0] < -0.8][:16]
            successes[push] += sum(
                RunTaskEpisode(sim, chains["home"], agent, episodes, k, seed, fixed_step_time=1e-3)["success"]
                for k in back
            )
    assert successes[True] >= successes[False] + 8, successes


@pytest.mark.slow
def test_the_end_wall_push_backs_off_before_it_squeezes_the_puck_against_our_end_wall():
    """Two back-band pucks 2 cm off our end wall (noise off, the prepare task's agent, the shipped
    tuning off): backing off once the puck has moved 2.5 cm, the mallet was still pushing when the
    puck came back off the wall and squeezed it there, where it stayed; backing off after 1 cm
    (``back_moved_distance``) lets the rebound bring it into the hit region."""
    assert_prepare_outcomes(
        [(-0.92, -0.17), (-0.92, -0.40)],
        [(PrepareConfig(back_moved_distance=None), False), (PrepareConfig(back_moved_distance=0.01), True)],
    )
    for bad in (0.0, -0.01, float("nan")):
        with pytest.raises(ValueError, match="back_moved_distance"):
            PrepareConfig(back_moved_distance=bad)
    with pytest.raises(ValueError, match="moved_distance"):
        PrepareConfig(moved_distance=0.0)


def test_the_end_touch_fields_are_checked():
    """``end_touch_gap`` and ``end_touch_margin`` refuse values the touch cannot use. (A puck
    starting under 1 cm off our end wall stays pinned there with or without the touch: the
    record is in docs/experiments.md, "systems/prepare_skill.py".)"""
    for bad in (-0.01, float("nan")):
        with pytest.raises(ValueError, match="end_touch_gap"):
            PrepareConfig(end_touch_gap=bad)
    with pytest.raises(ValueError, match="end_touch_margin"):
        PrepareConfig(end_touch_margin=float("inf"))


def test_the_end_touch_fires_only_for_a_back_band_start_within_the_gap():
    """The touch ends the push of a puck that started within ``end_touch_gap`` of our end wall,
    and of no other: a side puck or a back-band puck farther out keeps pushing until it has moved."""
    from airhockey.systems.prepare_skill import ACCELERATE, FINAL, PrepareSkill
    from airhockey.systems.robot_frame import BASE_X

    class View:  # the skill's reads of the agent state: the puck and the ee (R frame)
        def __init__(self):
            self.p, self.e = None, None

        def puck(self, s):
            return self.p

        def ee(self, s):
            return self.e

    contact = 0.03165 + 0.04815
    rest_x = BASE_X - 0.974 + 0.03165  # a puck centre against our end wall
    for gap, start_x, fires in (
        (0.03, rest_x + 0.01, True),
        (None, rest_x + 0.01, False),
        (0.03, rest_x + 0.04, False),
        (0.03, BASE_X - 0.5, False),
    ):
        skill = PrepareSkill(7, 0.04815, 0.02, PrepareConfig(end_touch_gap=gap))
        skill.view = View()
        puck = np.array([start_x, -0.2])
        skill.view.p, skill.view.e = puck, puck + np.array([contact + 0.001, 0.0])  # touching, not moved
        memory = np.array([ACCELERATE, contact, 0.0, 0.0, 0.0, *puck])
        memory, _, _ = skill.act(memory, 3, None)
        assert (memory[0] == FINAL) == fires, (gap, start_x)
        skill.view.e = puck + np.array([contact + 0.01, 0.0])  # 1 cm short of the touch: no trigger
        memory, _, _ = skill.act(np.array([ACCELERATE, contact, 0.0, 0.0, 0.0, *puck]), 3, None)
        assert memory[0] == ACCELERATE


def test_defend_hands_over_to_home_after_the_catch_not_at_the_contact_flag():
    """The defend task's agent, noise off, on two slow pucks (0.75 m/s from x_T 0.3, about
    0.25 m/s at the mallet): with the contact flag ending defend, Home took over 2 cm before the
    touch and drew the mallet back toward its home with the puck following, which ended behind
    the success region (x_T <= -0.8); ending defend once the catch shows in the puck's motion
    (DefendConfig / SwitcherRules default) leaves it stopped in the region."""
    import dataclasses

    from airhockey.diagrams.agent_chain import MakeNoisyWorld
    from airhockey.diagrams.harness.task_episodes import TaskEpisodes, TaskStart
    from airhockey.diagrams.hierarchical_agent import HierarchicalAgent, HierarchicalAgentConfig
    from airhockey.diagrams.world import WorldSimulation

    class SlowShots(TaskEpisodes):
        starts = [(0.3, -0.25), (0.3, 0.1)]

        def start(self, k):
            return TaskStart(np.array([*self.starts[k], 0.0, -0.75, 0.0, 0.0]))

    world, chains = MakeNoisyWorld(load_scenario("iiwa"), NoiseModel.off())
    sim = WorldSimulation(world, seed=0)
    episodes = SlowShots("defend", "iiwa", 0)
    for on_contact, expected in ((True, False), (False, True)):
        config = HierarchicalAgentConfig.for_task("defend")
        config = dataclasses.replace(
            config,
            rules=dataclasses.replace(config.rules, defend_done_on_contact=on_contact),
            skills=dataclasses.replace(
                config.skills,
                defend=dataclasses.replace(config.skills.defend, done_on_contact=on_contact),
                policies={**config.skills.policies, "defend": None},
            ),
        )  # the catch's rule
        agent = HierarchicalAgent("iiwa", world.control_period, config)
        for k in range(2):
            record, end = play_task_episode(world, sim, chains["home"], agent, episodes, k)
            assert record["success"] == expected, (on_contact, k, end)
            if expected:
                assert -0.75 < end[0] <= -0.2, end
            else:
                assert end[0] < -0.9, end


def test_defend_starts_on_a_fast_puck_still_on_the_opponents_half():
    """The defend task's agent, noise off, on 2.5 m/s pucks from T (0.3, +-0.37), running along a
    long rim: starting defend once the puck is past R x 1.36 (SPEC section 11's home rule first)
    left the mallet short of the path, and the glancing contact sent the puck back across the
    centre line; starting it at once (SwitcherRules.fast_approach_beyond_home_x) stops it. The
    catch alone, without a defend policy: the test is of the switcher's rule."""
    from airhockey.diagrams.agent_chain import MakeNoisyWorld
    from airhockey.diagrams.harness.task_episodes import TaskEpisodes, TaskStart
    from airhockey.diagrams.world import WorldSimulation
    from airhockey.systems.defend_skill import DefendConfig

    class RimShots(TaskEpisodes):
        def start(self, k):
            return TaskStart(np.array([0.3, (0.37, -0.37)[k], 0.0, -2.5, 0.0, 0.0]))

    world, chains = MakeNoisyWorld(load_scenario("iiwa"), NoiseModel.off())
    sim = WorldSimulation(world, seed=0)
    episodes = RimShots("defend", "iiwa", 0)
    for at_once in (False, True):
        agent = defend_task_agent_with_catch(DefendConfig().intercept, early_start=at_once)("iiwa")
        for k in range(2):
            record, end = play_task_episode(world, sim, chains["home"], agent, episodes, k)
            assert record["success"] == at_once, (at_once, k, end)
            if not at_once:
                assert end[0] > -0.05, end  # back at the centre line


SHIPPED_BEYOND = ReturnHomeConfig().joint_space_beyond


def home_rig(policy, beyond=SHIPPED_BEYOND, noise=None):
    """The home skill's rig (noise on unless given) with ``policy`` and ``joint_space_beyond``."""
    configs = SkillConfigs(policies={"home": policy}, home=ReturnHomeConfig(joint_space_beyond=beyond))
    return MakeSkillRig(load_scenario("iiwa"), "home", noise=noise or NoiseModel(), configs=configs)


def harvested_configuration(target, steps=40):
    """A configuration the arm reaches through the DiffIkConstraintLayer (the home task's starts)."""
    layer = DiffIkConstraintLayer("iiwa", 0.02)
    state = layer.initial_state(layer.kinematics.spec.q_home)
    for _ in range(steps):
        state = layer.step(state, np.asarray(target, float))
    return state[:7], state[7:14]


@pytest.mark.slow
@pytest.mark.parametrize("policy", [None, "default"])  # the fallback, the shipped residual policy
@pytest.mark.parametrize("target", [(0.96, 0.41), (1.13, 0.03), (0.98, -0.43), (0.7, 0.4)])
def test_return_home_reaches_q_home(target, policy):
    rig = home_rig(policy)
    assert rig.skill.uses_policy == (policy is not None)
    q, v = harvested_configuration(target)
    rig.reset(0, q=q, v=v)
    q_home = rig.world.robot("home").q_home
    assert np.max(np.abs(q - q_home)) > 0.2  # it starts well away
    run_until(rig, 150, lambda: False)
    q_end = rig.world.robot_state(rig.simulation.context, "home")[:7]
    assert np.max(np.abs(q_end - q_home)) < 0.05
    assert rig.done()
    violations = rig.chain.constraint_report(rig.simulation.context).violation_steps
    assert violations["joint_pos"] == violations["link"] == 0, violations


@pytest.mark.parametrize("policy", [None, "default"])
def test_return_home_leaves_our_back_corner(policy):
    """The arm as a hit on a puck resting in our back corner left it in a game: the ee at
    R (0.600, -0.461), beyond the AtacomLayer's margins of both the x and the y bound. Home pinned
    it there (the fallback ended 2.6 rad from q_home, wandering, the policy 1.4 rad); now it goes
    home within 250 steps (noise on) with no violation."""
    rig = home_rig(policy)
    q = np.array([-0.2411, 0.0056, -0.268, -1.7161, -0.2171, 0.8687, 0.0228])
    ee = rig.skill.kinematics.ee_position(q)
    assert ee[0] < 0.58415 + 0.02 and ee[1] < -(0.47085 - 0.02)  # beyond both margins
    rig.reset(0, q=q, v=np.zeros(7))
    run_until(rig, 250, lambda: False)
    q_end = rig.world.robot_state(rig.simulation.context, "home")[:7]
    assert np.max(np.abs(q_end - rig.world.robot("home").q_home)) < 0.05
    violations = rig.chain.constraint_report(rig.simulation.context).violation_steps
    assert violations == {"joint_pos": 0, "joint_vel": 0, "ee": 0, "link": 0}, violations


# (q, v) where HOME began in games against the baseline (the game agent, noise on): after a
# counter-attack, joint 4 on the AtacomLayer's bound and the ee on the side wall at R (0.94, -0.44)
# (HOME held it there for 12 s, and the puck lay until the 15 s fault); after a long strike, the
# arm stretched at R (1.06, 0.11).
STALLED_HOME_START = (
    [-1.6015, 0.8944, 1.0146, -1.87, -1.0324, -0.2776, 0.2746],
    [0.6258, -0.7748, -0.6064, -0.0045, 0.6012, -0.2024, 0.1754],
)
STRETCHED_HOME_START = (
    [-0.3731, 1.2148, 0.5223, -0.112, 0.2585, 1.4648, -0.0066],
    [0.0439, -0.6979, -0.5196, -0.7626, -0.2095, -0.3711, -0.0591],
)


@pytest.mark.parametrize("policy", [None, "default"])
def test_return_home_leaves_the_joint_bound_and_side_wall_where_a_game_stalled_it(policy):
    """From a game's stalled HOME (above) the joint-space move brings the ee home within 2 s and
    the joints within 0.05 rad of q_home in 3 s (noise on), with no violation; the ee approach
    alone, policy or not, is still away after 6 s."""
    q_start, v_start = (np.array(x) for x in STALLED_HOME_START)
    for beyond, steps in ((SHIPPED_BEYOND, 150), (None, 300)):
        rig = home_rig(policy, beyond)
        q_home = rig.world.robot("home").q_home
        rig.reset(0, q=q_start, v=v_start)
        was_done = []
        run_until(rig, steps, lambda: was_done.append(rig.done()) or False)
        q_end = rig.world.robot_state(rig.simulation.context, "home")[:7]
        if beyond is None:
            assert not any(was_done) and np.max(np.abs(q_end - q_home)) > 0.5, q_end
            continue
        assert any(was_done[:100]), "not home within 2 s"
        assert np.max(np.abs(q_end - q_home)) < 0.05, q_end
        violations = rig.chain.constraint_report(rig.simulation.context).violation_steps
        assert violations == {"joint_pos": 0, "joint_vel": 0, "ee": 0, "link": 0}, violations


def test_return_home_from_a_stretched_arm_moves_in_joint_space_and_arrives_sooner():
    """After a long strike (above) the shipped skill reaches home in under 2.5 s (noise off), sooner
    than the ee approach, and hands back to the ee approach (the policy's) near q_home."""
    q_start, v_start = (np.array(x) for x in STRETCHED_HOME_START)
    done_at = {}
    for beyond in (SHIPPED_BEYOND, None):
        rig = home_rig("default", beyond, NoiseModel.off())
        rig.reset(0, q=q_start, v=v_start)
        modes = []
        context = rig.skill.GetMyContextFromRoot(rig.simulation.context)
        for k in range(1, 301):
            rig.simulation.step()
            modes.append(rig.skill.memory(context)[0])
            if rig.done():
                done_at[beyond] = k
                break
        if beyond is not None:
            assert modes[0] == 1.0 and modes[-1] == 0.0, modes  # joint space first, the ee approach last
    assert done_at[SHIPPED_BEYOND] < 125, done_at
    assert done_at[SHIPPED_BEYOND] < done_at.get(None, 301), done_at


def test_return_home_near_q_home_is_the_ee_approach_unchanged():
    """A home-task start within joint_space_beyond of q_home plays the same steps with the
    joint-space mode on or off."""
    q, v = harvested_configuration((0.96, 0.41))
    q_home = MakeSkill(Skill.HOME, "iiwa", 0.02).kinematics.spec.q_home
    assert 0.2 < np.max(np.abs(q - q_home)) < SHIPPED_BEYOND
    paths = []
    for beyond in (SHIPPED_BEYOND, None):
        rig = home_rig("default", beyond, NoiseModel.off())
        rig.reset(0, q=q, v=v)
        path = []
        run_until(rig, 60, lambda: path.append(rig.world.robot_state(rig.simulation.context, "home").copy()) or False)
        paths.append(np.array(path))
    np.testing.assert_array_equal(paths[0], paths[1])


@pytest.mark.parametrize(
    "fields,message",
    [
        ({"joint_space_beyond": 0.2}, "joint_space_beyond"),
        ({"joint_space_beyond": math.inf}, "joint_space_beyond"),
        ({"joint_space_within": 0.0}, "joint_space_within"),
        ({"home_tolerance": -0.01}, "home_tolerance"),
    ],
)
def test_return_home_config_rejects_bad_values(fields, message):
    with pytest.raises(ValueError, match=message):
        ReturnHomeConfig(**fields)


@pytest.mark.parametrize("y,heading", [(-0.21, 0.27), (-0.10, 0.17)])
def test_defend_fallback_stops_a_2_m_per_s_puck_on_our_half(y, heading):
    """Two 2 m/s shots from the opponent's half, stopped in the success region."""
    rig = MakeSkillRig(
        load_scenario("iiwa"), "defend", noise=NoiseModel.off(), configs=SkillConfigs(policies={"defend": None})
    )  # the fallback
    rig.reset(0, puck_state=[0.3, y, 0, -2.0 * math.cos(heading), 2.0 * math.sin(heading), 0])
    conceded = lambda: rig.world.referee_status(rig.simulation.context)["goals_away"] > 0
    slow = lambda: np.hypot(*rig.world.puck_state(rig.simulation.context)[3:5]) < 0.1
    was_done = []
    run_until(rig, 300, lambda: was_done.append(rig.done()) or conceded() or slow())
    p = rig.world.puck_state(rig.simulation.context)
    assert not conceded()
    assert -0.8 < p[0] <= -0.2 and p[3] < 0.1, p
    assert any(was_done)  # the skill said it was done (hit, or the puck moving away / slow)


@pytest.mark.parametrize("y,heading,speed", [(0.05, 0.1, 1.0), (-0.2, -0.2, 1.2)])
def test_defend_fallback_stops_a_slow_puck_on_its_slow_line(y, heading, speed):
    """A puck at or below the catch's ``slow_speed``, from the centre line: met on the slow line
    and stopped there, in the success region, with no goal against."""
    from airhockey.systems.defend_skill import DefendConfig

    line_T = DefendConfig().intercept.slow_line_x - 1.51
    assert speed <= DefendConfig().intercept.slow_speed
    rig = MakeSkillRig(
        load_scenario("iiwa"), "defend", noise=NoiseModel.off(), configs=SkillConfigs(policies={"defend": None})
    )
    rig.reset(0, puck_state=[0.0, y, 0, -speed * math.cos(heading), speed * math.sin(heading), 0])
    conceded = lambda: rig.world.referee_status(rig.simulation.context)["goals_away"] > 0
    stopped = lambda: np.hypot(*rig.world.puck_state(rig.simulation.context)[3:5]) < 0.05
    run_until(rig, 300, lambda: conceded() or stopped())
    p = rig.world.puck_state(rig.simulation.context)
    assert not conceded()
    assert stopped() and -0.8 < p[0] <= -0.2, p
    assert abs(p[0] - line_T) < 0.1, (p, line_T)  # where the catch met it


@pytest.mark.parametrize(
    "puck",
    [
        [0.3, 0.2, 0.0, -1.6, 0.9, 0.0],  # one bounce off the +y rim
        [0.5, -0.3, 0.0, -2.2, -0.7, 0.0],  # one off the -y rim
        [0.2, 0.0, 0.0, -1.0, 0.05, 0.0],
    ],
)  # straight, slow
def test_the_path_prediction_matches_the_world_puck(puck):
    """The defend catch's path prediction (rim bounces by the world's impact law, damping) against
    the simulated puck: where and when it crosses a line on our half (T x = -0.5, clear of the
    arm at home)."""
    from airhockey.systems.policy_skill import predict_path_to_line

    rig = MakeSkillRig(load_scenario("iiwa"), "home", noise=NoiseModel.off())
    rig.reset(0, puck_state=puck)
    line = -0.5
    predicted = predict_path_to_line(puck[:2], puck[3:5], line)
    assert predicted is not None
    point, t_predicted, v_predicted = predicted
    previous, t = rig.world.puck_state(rig.simulation.context), 0.0
    bounces = 0
    for _ in range(150):
        rig.simulation.step()
        t += 0.02
        p = rig.world.puck_state(rig.simulation.context)
        bounces += np.sign(p[4]) != np.sign(previous[4])
        if p[0] <= line:
            f = (previous[0] - line) / (previous[0] - p[0])  # interpolate within the step
            y, t_cross = previous[1] + f * (p[1] - previous[1]), t - 0.02 + f * 0.02
            break
        previous = p
    else:
        raise AssertionError("the puck never crossed the line")
    assert bounces == (1 if abs(puck[4]) > 0.5 else 0)
    assert abs(point[1] - y) < 0.01, (point, y)
    assert abs(t_predicted - t_cross) < 0.02, (t_predicted, t_cross)
    assert np.allclose(v_predicted, p[3:5], atol=0.05), (v_predicted, p[3:5])


@pytest.mark.parametrize(
    "bad,match",
    [
        ({"damping": -0.1}, "damping"),
        ({"meet_time": 0.0}, "meet_time"),
        ({"slow_speed": 2.0, "fast_speed": 1.5}, "slow_speed"),
        ({"meet_speed": float("nan")}, "meet_speed"),
    ],
)
def test_a_bad_intercept_config_is_rejected(bad, match):
    from airhockey.systems.policy_skill import InterceptConfig

    with pytest.raises(ValueError, match=match):
        InterceptConfig(**bad)


def test_the_path_prediction_rejects_a_puck_that_stops_or_moves_away():
    from airhockey.systems.policy_skill import predict_path_to_line

    assert predict_path_to_line([0.5, 0.0], [0.3, 0.0], -0.5) is None  # moving away
    assert predict_path_to_line([0.5, 0.0], [-0.3, 0.0], -0.5) is None  # stops after 0.6 m
    assert predict_path_to_line([0.5, 0.0], [-0.3, 0.0], -0.5, damping=0.0) is not None


def test_the_defend_catch_waits_on_its_configured_lines():
    """The defend catch (along the path) waits at rest where the puck's path crosses
    ``slow_line_x`` for a puck at or below ``slow_speed`` and ``line_x`` for one at or above
    ``fast_speed``: the configured lines are where the defend catches."""
    from airhockey.systems.defend_skill import DefendConfig
    from airhockey.systems.policy_skill import intercept_target

    class View:
        def __init__(self, puck, velocity, ee):
            self.puck = lambda s: np.array(puck, float)
            self.puck_velocity = lambda s: np.array(velocity, float)
            self.ee = lambda s: np.array(ee, float)

    config = DefendConfig().intercept
    assert config.along_path and config.slow_line_x != config.line_x
    for speed, line in ((0.8 * config.slow_speed, config.slow_line_x), (1.1 * config.fast_speed, config.line_x)):
        target, velocity = intercept_target(View([1.6, 0.05], [-speed, 0.0], [0.6, 0.0]), None, config, 0.04815)
        assert target == pytest.approx([line, 0.05]), speed
        assert np.allclose(velocity, 0.0), speed


@pytest.mark.parametrize("heading", [0.3, -0.45])
def test_the_defend_catch_along_the_path_takes_the_speed_of_an_angled_puck(heading):
    """An angled 1.8 m/s puck: the mallet meets it on its path moving along with it, so the
    contact is central and the puck keeps little speed in any direction (the catch along x alone,
    with the mallet level with the puck's crossing, leaves more)."""
    import dataclasses

    from airhockey.systems.defend_skill import DefendConfig

    def speed_after_contact(along_path):
        config = DefendConfig()
        config = dataclasses.replace(config, intercept=dataclasses.replace(config.intercept, along_path=along_path))
        rig = MakeSkillRig(
            load_scenario("iiwa"),
            "defend",
            noise=NoiseModel.off(),
            configs=SkillConfigs(defend=config, policies={"defend": None}),
        )
        rig.reset(
            0,
            puck_state=[
                0.2,
                -0.15 * math.copysign(1, heading),
                0,
                -1.8 * math.cos(heading),
                1.8 * math.sin(heading),
                0,
            ],
        )
        from airhockey.systems.robot_frame import BASE_X
        from airhockey.systems.robot_kinematics import RobotKinematics

        kinematics = RobotKinematics("iiwa")

        def touching():
            q = rig.world.robot_state(rig.simulation.context, "home")[:7]
            mallet = kinematics.ee_position(q)[:2] - [BASE_X, 0.0]
            return np.hypot(*(rig.world.puck_state(rig.simulation.context)[:2] - mallet)) < 0.0798 + 0.01

        assert run_until(rig, 150, touching) < 150
        for _ in range(4):  # the contact lasts about 15 ms; read the puck once it has left
            rig.simulation.step()
        return float(np.hypot(*rig.world.puck_state(rig.simulation.context)[3:5]))

    along, level = speed_after_contact(True), speed_after_contact(False)
    assert along < 0.3, along
    assert along < level, (along, level)


@pytest.mark.parametrize("policy", [None, "default"])  # the fallback, the shipped residual policy
def test_counter_attack_returns_the_puck_at_speed(policy):
    rig = MakeSkillRig(
        load_scenario("iiwa"),
        "counter_attack",
        noise=NoiseModel.off(),
        configs=SkillConfigs(policies={"counter_attack": policy}),
    )
    assert rig.skill.uses_policy == (policy is not None)
    rig.reset(0, puck_state=[0.3, 0.1, 0, -2.0, 0.0, 0])
    puck = lambda: rig.world.puck_state(rig.simulation.context)
    run_until(rig, 200, lambda: puck()[0] > 0 and puck()[3] > 0)
    assert puck()[0] > 0 and puck()[3] > 1.0, puck()


def test_policy_file_round_trip_and_hosting(tmp_path):
    rng = np.random.default_rng(0)
    skill = MakeSkill(Skill.DEFEND, "iiwa", 0.02, SkillConfigs(policies={"defend": None}))
    size = skill.view.size
    policy = PolicyNetwork(
        [rng.normal(size=(16, size)), rng.normal(size=(7, 16))],
        [rng.normal(size=16), rng.normal(size=7)],
        config={"note": "test"},
    )
    path = tmp_path / "defend.pt"
    policy.save(path)
    loaded = PolicyNetwork.load(path)
    s = rng.uniform(-1, 1, size)
    assert np.allclose(loaded(s), policy(s), atol=1e-5)
    assert loaded.config == {"note": "test"}
    hosted = MakeSkill(Skill.DEFEND, "iiwa", 0.02, SkillConfigs(policies={"defend": str(path)}))
    assert hosted.uses_policy and not skill.uses_policy
    raw = hosted.kinematics.ee_position(hosted.kinematics.spec.q_home)  # any raw state will do
    state = np.concatenate([[1.2, 0.1, -1.0, 0.0], hosted.kinematics.spec.q_home, np.zeros(7), raw[:2], [0, 0, 0]])
    context = hosted.CreateDefaultContext()
    hosted.GetInputPort("agent_state").FixValue(context, state)
    lo, hi = agent_state_bounds(hosted.kinematics)
    assert np.allclose(
        hosted.GetOutputPort("action").Eval(context), policy(scale_agent_state(state, lo, hi)), atol=1e-5
    )


def test_a_residual_policy_adds_its_scaled_output_to_the_fallback(tmp_path):
    """A policy file with ``residual: r`` acts as fallback + r * policy, clipped to [-1, 1]."""
    fallback = MakeSkill(Skill.HOME, "iiwa", 0.02, SkillConfigs(policies={"home": None}))
    size, n = fallback.view.size, 7
    bias = np.array([0.9, -0.9, 0.5, 0.0, -0.2, 3.0, -3.0])  # tanh: a known output whatever the state
    policy = PolicyNetwork([np.zeros((n, size))], [bias], config={"residual": 0.5})
    path = tmp_path / "home.pt"
    policy.save(path)
    hosted = MakeSkill(Skill.HOME, "iiwa", 0.02, SkillConfigs(policies={"home": str(path)}))
    assert hosted.residual_scale == 0.5
    k = hosted.kinematics
    q = k.spec.q_home + np.array([0.3, -0.2, 0.1, 0.25, 0.0, -0.3, 0.2])
    ee = k.ee_position(q)
    state = np.concatenate([[1.2, 0.1, -1.0, 0.0], q, np.zeros(7), ee[:2], [0, 0, 0]])
    actions = []
    for system in (fallback, hosted):
        context = system.CreateDefaultContext()
        system.GetInputPort("agent_state").FixValue(context, state)
        actions.append(system.GetOutputPort("action").Eval(context))
    base, residual = actions
    assert np.max(np.abs(base)) > 0.05  # the fallback does act here
    expected = np.clip(base + 0.5 * np.tanh(bias), -1.0, 1.0)
    assert np.allclose(residual, expected, atol=1e-6)
    assert not np.allclose(residual, base)


def test_a_fading_residual_policy_leaves_the_last_stretch_home_to_the_fallback(tmp_path):
    """``residual_fade: f`` in the policy file: near q_home the policy's part shrinks linearly to
    nothing (the arm settles where the fallback puts it), and from f rad away it acts in full."""
    from airhockey.systems.policy_skill import residual_fade

    fallback = MakeSkill(Skill.HOME, "iiwa", 0.02, SkillConfigs(policies={"home": None}))
    size, n = fallback.view.size, 7
    bias = np.full(n, 0.8)
    path = tmp_path / "home.pt"
    PolicyNetwork([np.zeros((n, size))], [bias], config={"residual": 0.5, "residual_fade": 0.2}).save(path)
    hosted = MakeSkill(Skill.HOME, "iiwa", 0.02, SkillConfigs(policies={"home": str(path)}))
    assert hosted.residual_fade == 0.2
    k = hosted.kinematics
    for offset, factor in ((0.0, 0.0), (0.05, 0.25), (0.1, 0.5), (0.2, 1.0), (0.4, 1.0)):
        q = k.spec.q_home + offset * np.array([1.0, -0.5, 0.2, 0.3, 0.0, -0.4, 0.1])
        assert residual_fade(q, k.spec.q_home, 0.2) == pytest.approx(factor)
        state = np.concatenate([[1.2, 0.1, 0.0, 0.0], q, np.zeros(7), k.ee_position(q)[:2], [0, 0, 0]])
        actions = []
        for system in (fallback, hosted):
            context = system.CreateDefaultContext()
            system.GetInputPort("agent_state").FixValue(context, state)
            actions.append(system.GetOutputPort("action").Eval(context))
        expected = np.clip(actions[0] + 0.5 * factor * np.tanh(bias), -1.0, 1.0)
        assert np.allclose(actions[1], expected, atol=1e-6), offset
    assert residual_fade(k.spec.q_home, k.spec.q_home, 0.0) == 1.0  # no fade


def test_bad_policy_files_are_rejected(tmp_path):
    with pytest.raises(FileNotFoundError):
        PolicyNetwork.load(tmp_path / "missing.pt")
    import torch

    torch.save({"format": "something-else"}, tmp_path / "other.pt")
    with pytest.raises(ValueError, match="not an airhockey-policy-v1"):
        PolicyNetwork.load(tmp_path / "other.pt")
    wrong = PolicyNetwork([np.zeros((4, 5))], [np.zeros(4)])
    with pytest.raises(ValueError, match="policy maps 5 -> 4"):
        DefendSkill("iiwa", 0.02, policy=wrong)
    with pytest.raises(ValueError, match="policies name skills"):
        SkillConfigs(policies={"hit": None})


def test_shipped_theta_is_taken_unless_a_theta_is_given(tmp_path, monkeypatch):
    import json as _json

    import airhockey.diagrams.skills as skills

    monkeypatch.setattr(skills, "THETA_DIR", tmp_path)
    (tmp_path / "iiwa").mkdir()
    tuned = [0.02, 0.04, 3e-4, 9e-5]
    (tmp_path / "iiwa" / "hit.json").write_text(_json.dumps({"theta": tuned}))
    assert MakeSkill(Skill.HIT, "iiwa", 0.02).config.theta == tuple(tuned)
    own = (0.01, 0.01, 1e-4, 1e-4)
    assert MakeSkill(Skill.HIT, "iiwa", 0.02, SkillConfigs(hit=HitConfig(theta=own))).config.theta == own
    assert MakeSkill(Skill.HIT, "iiwa", 0.02, SkillConfigs(use_shipped_theta=False)).config.theta == HitConfig().theta
    (tmp_path / "iiwa" / "hit.json").write_text(_json.dumps({"theta": [1, 2]}))
    with pytest.raises(ValueError, match="4 numbers"):
        MakeSkill(Skill.HIT, "iiwa", 0.02)


def test_the_shipped_hit_tuning_turns_the_wall_wait_on_and_keeps_the_reference_theta():
    """models/theta/iiwa/hit.json (the PGPE run on wall_wait_y) is what the hit skill runs by
    default: a wait threshold inside the rim line, theta the reference's."""
    from airhockey.diagrams.skills import shipped_tuning
    from airhockey.systems.table_geometry import TableGeometry

    theta, parameters = shipped_tuning("iiwa", Skill.HIT)
    assert theta == HitConfig().theta and set(parameters) == {"wall_wait_y"}
    rim_line = TableGeometry().half_width - TableGeometry().puck_radius
    config = MakeSkill(Skill.HIT, "iiwa", 0.02).config
    assert 0.40 < config.wall_wait_y < rim_line <= HitConfig().wall_wait_y
    assert MakeSkill(Skill.HIT, "iiwa", 0.02, SkillConfigs(use_shipped_theta=False)).config.wall_wait_y == 0.5


def test_the_shipped_prepare_tuning_turns_the_end_touch_on_and_keeps_the_reference_theta():
    """models/theta/iiwa/prepare.json (the PGPE run on the end-wall touch) is what the prepare skill
    runs by default: the touch on for pucks that start within about 3 cm of our end wall (past the
    1 cm they cannot move before they meet it), with a margin of a few mm, theta unchanged."""
    from airhockey.diagrams.skills import shipped_tuning

    theta, parameters = shipped_tuning("iiwa", Skill.PREPARE)
    assert theta == PrepareConfig().theta and set(parameters) == {"end_touch_gap", "end_touch_margin"}
    config = MakeSkill(Skill.PREPARE, "iiwa", 0.02).config
    assert 0.02 < config.end_touch_gap < 0.05 and 0.0 <= config.end_touch_margin < 0.005
    assert MakeSkill(Skill.PREPARE, "iiwa", 0.02, SkillConfigs(use_shipped_theta=False)).config.end_touch_gap is None


def test_shipped_parameters_fill_only_the_fields_left_at_their_default(tmp_path, monkeypatch):
    import json as _json

    import airhockey.diagrams.skills as skills

    monkeypatch.setattr(skills, "THETA_DIR", tmp_path)
    (tmp_path / "iiwa").mkdir()
    tuned = [0.02, 0.04, 3e-4, 9e-5]
    (tmp_path / "iiwa" / "hit.json").write_text(
        _json.dumps({"theta": tuned, "parameters": {"strike_speed": 1.2, "strike_lead": 0.22}})
    )
    config = MakeSkill(Skill.HIT, "iiwa", 0.02).config
    assert (config.theta, config.strike_speed, config.strike_lead) == (tuple(tuned), 1.2, 0.22)
    assert config.mallet_restitution == HitConfig().mallet_restitution  # not tuned: the default
    own = MakeSkill(Skill.HIT, "iiwa", 0.02, SkillConfigs(hit=HitConfig(strike_speed=1.5))).config
    assert (own.strike_speed, own.strike_lead, own.theta) == (1.5, 0.22, tuple(tuned))  # the caller's value stays
    off = MakeSkill(Skill.HIT, "iiwa", 0.02, SkillConfigs(use_shipped_theta=False)).config
    assert off == HitConfig()
    (tmp_path / "iiwa" / "hit.json").write_text(_json.dumps({"theta": tuned, "parameters": {"strike_sped": 1.2}}))
    with pytest.raises(ValueError, match="fields of HitConfig"):
        MakeSkill(Skill.HIT, "iiwa", 0.02)


def test_a_residual_policy_keeps_the_intercept_it_was_trained_on(tmp_path):
    """The policy file names the fallback under it; the skill's default intercept may move on."""
    from airhockey.systems.defend_skill import DefendConfig
    from airhockey.systems.policy_skill import InterceptConfig

    skill = MakeSkill(Skill.DEFEND, "iiwa", 0.02, SkillConfigs(policies={"defend": None}))
    size = skill.view.size
    trained_on = {"line_x": 0.85, "max_y": 0.4, "meet_time": 0.15, "meet_speed": -0.55, "meet_min_speed": 0.0}
    zero = PolicyNetwork(
        [np.zeros((8, size)), np.zeros((7, 8))],
        [np.zeros(8), np.zeros(7)],
        config={"residual": 0.4, "intercept": trained_on},
    )
    path = tmp_path / "defend.pt"
    zero.save(path)
    hosted = MakeSkill(Skill.DEFEND, "iiwa", 0.02, SkillConfigs(policies={"defend": str(path)}))
    assert hosted.base_intercept == InterceptConfig(**trained_on) != hosted.config.intercept
    # A zero residual gives exactly the action of the fallback it was trained on.
    old = MakeSkill(
        Skill.DEFEND,
        "iiwa",
        0.02,
        SkillConfigs(defend=DefendConfig(intercept=InterceptConfig(**trained_on)), policies={"defend": None}),
    )
    raw = hosted.kinematics.ee_position(hosted.kinematics.spec.q_home)
    state = np.concatenate([[1.2, 0.1, -2.0, 0.3], hosted.kinematics.spec.q_home, np.zeros(7), raw[:2], [0, 0, 0]])
    actions = []
    for system in (hosted, old, skill):
        context = system.CreateDefaultContext()
        system.GetInputPort("agent_state").FixValue(context, state)
        system.GetInputPort("active_skill").FixValue(context, [float(Skill.DEFEND)])
        actions.append(system.GetOutputPort("action").Eval(context))
    assert np.allclose(actions[0], actions[1])
    assert not np.allclose(actions[0], actions[2])  # the new default fallback differs
    bad = PolicyNetwork(
        [np.zeros((8, size)), np.zeros((7, 8))],
        [np.zeros(8), np.zeros(7)],
        config={"residual": 0.4, "intercept": {"line": 0.8}},
    )
    bad.save(tmp_path / "bad.pt")
    with pytest.raises(ValueError, match="not an InterceptConfig"):
        MakeSkill(Skill.DEFEND, "iiwa", 0.02, SkillConfigs(policies={"defend": str(tmp_path / "bad.pt")}))


@pytest.mark.parametrize("skill,residual", [(Skill.HOME, 0.3), (Skill.DEFEND, 0.1), (Skill.COUNTER_ATTACK, 0.4)])
def test_the_shipped_policies_are_loaded_by_default(skill, residual):
    from airhockey.diagrams.skills import default_policy_path

    path = default_policy_path("iiwa", skill)
    assert path.is_file()
    system = MakeSkill(skill, "iiwa", 0.02)
    assert system.uses_policy and system.residual_scale == residual
    record = path.parent / f"{skill.name.lower()}_training"
    for name in ("config.yaml", "progress.csv", "learning_curve.png", "summary.json", "evaluation.json"):
        assert (record / name).is_file(), name


def test_the_shipped_defend_policy_is_the_recorded_run_on_the_current_catch():
    """The shipped defend policy is a residual on the along-path catch, trained with the effort
    term: its record holds the run's config (the one in training/configs), and the policy names
    the catch it was trained on, the current default, so the skill runs the run's setting. The
    run before it (no effort term) stays on record with its policy, which loads as well."""
    from airhockey.diagrams.skills import default_policy_path
    from airhockey.systems.defend_skill import DefendConfig
    from airhockey.systems.policy_skill import InterceptConfig
    from airhockey.training.sac import SacConfig

    path = default_policy_path("iiwa", Skill.DEFEND)
    record = path.parent / "defend_training"
    recorded = SacConfig.from_yaml(record / "config.yaml")
    assert recorded == SacConfig.from_yaml(Path(__file__).parents[1] / "training/configs/sac_defend_iiwa.yaml")
    assert recorded.env.rewards.effort > 0.0 and recorded.env.hand_over and recorded.env.commanded_joints
    shipped = MakeSkill(Skill.DEFEND, "iiwa", 0.02)
    assert shipped.uses_policy and shipped.residual_scale == recorded.env.residual == 0.1
    assert shipped.policy.config["total_steps"] == recorded.total_steps
    assert (
        shipped.base_intercept
        == DefendConfig().intercept
        == InterceptConfig(**PolicyNetwork.load(path).config["intercept"])
    )
    previous = record / "previous_run"
    for name in (
        "config.yaml",
        "progress.csv",
        "learning_curve.png",
        "summary.json",
        "evaluation.json",
        "residual_policy_100k.pt",
    ):
        assert (previous / name).is_file(), name
    assert SacConfig.from_yaml(previous / "config.yaml").env.rewards.effort == 0.0  # the default: no effort term
    hosted = MakeSkill(
        Skill.DEFEND, "iiwa", 0.02, SkillConfigs(policies={"defend": str(previous / "residual_policy_100k.pt")})
    )
    assert hosted.uses_policy and hosted.base_intercept == DefendConfig().intercept


@pytest.mark.slow
def test_the_defend_task_agent_with_the_shipped_policy_stops_the_pucks():
    """The defend task's agent as shipped (the trained residual on the catch) through the
    harness on 60 SPEC defend starts (seed 1, noise on, the agent step fixed at 1 ms so that the
    machine's load does not count): at least 0.80 succeed (the training issue's target; 3 000
    episodes on seeds 0-5 and 10-18 gave 0.914) and no constraint is violated."""
    from airhockey.diagrams.harness.evaluation import Evaluate

    assert MakeSkill(Skill.DEFEND, "iiwa", 0.02).uses_policy
    result = Evaluate("defend", episodes=60, seed=1, show_progress=False, fixed_step_time=0.001)
    assert result["success_rate"] >= 0.80, result["success_rate"]
    assert sum(result["violations"].values()) == 0, result["violations"]


@pytest.mark.slow
def test_the_along_path_catch_defends_more_pucks_than_the_catch_along_x():
    """The evaluation harness on 60 SPEC defend starts (seed 1, noise on): the defend task's agent
    with the along-path catch against the same agent with the previous catch (level with the
    puck's crossing, giving way along x at 0.4 of its speed from 0.15 s before), no constraint
    violated. A late agent step (``computation_time``) is left out: it measures the machine's load,
    and the full suite on two cores has made one."""
    from airhockey.diagrams.harness.evaluation import Evaluate
    from airhockey.systems.defend_skill import DefendConfig
    from airhockey.systems.policy_skill import InterceptConfig

    agent = defend_task_agent_with_catch
    along = Evaluate("defend", agent=agent(DefendConfig().intercept), episodes=60, seed=1, show_progress=False)
    along_x = Evaluate(
        "defend",
        agent=agent(InterceptConfig(line_x=0.72, meet_speed=-0.4, meet_time=0.15)),
        episodes=60,
        seed=1,
        show_progress=False,
    )
    assert along["success_rate"] >= along_x["success_rate"] + 0.1, (along["success_rate"], along_x["success_rate"])
    assert along["success_rate"] >= 0.7, along["success_rate"]
    assert sum(along["violations"][name] for name in ("joint_pos", "joint_vel", "ee", "link")) == 0, along["violations"]


@pytest.mark.slow
def test_the_shipped_counter_attack_policy_does_as_well_as_the_fallback():
    """SPEC section 7 counter-attack starts, noise on, 60 seeded episodes (seed 1): the residual
    policy returns as many pucks at speed as the strike fallback it was trained on (the shipped
    record measures parity over 600 episodes), with no constraint violated."""
    from airhockey.diagrams.harness.task_episodes import RunSkillEpisodes

    trained = RunSkillEpisodes("counter_attack", episodes=60, seed=1, noise=NoiseModel())
    fallback = RunSkillEpisodes(
        "counter_attack",
        episodes=60,
        seed=1,
        noise=NoiseModel(),
        configs=SkillConfigs(policies={"counter_attack": None}),
    )
    assert trained["successes"] >= fallback["successes"] - 2, (trained["successes"], fallback["successes"])
    assert trained["episodes_with_violation"] == {"joint_pos": 0, "joint_vel": 0, "ee": 0, "link": 0}


@pytest.mark.slow
def test_the_shipped_home_policy_reaches_home_wherever_the_puck_is():
    """20 seeded SPEC home starts (noise on) with the puck anywhere on the table (the training
    env's starts): the shipped residual policy settles within 0.05 rad of q_home every time, with
    no joint_pos or ee violation, and reaches the skill's end (ee within 5 cm) no later on average
    than the fallback (the record's 100-episode figures: 26.5 against 29.0 steps)."""
    from airhockey.diagrams.harness.task_episodes import RunSkillEpisodes, TaskEpisodes, TaskStart
    from airhockey.training.envs import random_resting_or_slow_puck

    class PuckAnywhere(TaskEpisodes):
        def start(self, episode):
            start = super().start(episode)
            return TaskStart(random_resting_or_slow_puck(np.random.default_rng([1, episode])), q=start.q, v=start.v)

    results = {}
    for policy in ("default", None):
        assert MakeSkill(Skill.HOME, "iiwa", 0.02, SkillConfigs(policies={"home": policy})).uses_policy == (
            policy is not None
        )
        results[policy] = result = RunSkillEpisodes(
            "home",
            episodes=20,
            seed=1,
            noise=NoiseModel(),
            configs=SkillConfigs(policies={"home": policy}),
            task_episodes=PuckAnywhere("home", "iiwa", seed=1),
        )
        assert result["successes"] == 20 and result["done_episodes"] == 20, (policy, result)
        assert result["episodes_with_violation"]["joint_pos"] == result["episodes_with_violation"]["ee"] == 0, (
            policy,
            result,
        )
    assert results["default"]["done_step_mean"] <= results[None]["done_step_mean"], results


def _direct_shot():
    """The hit memory's shot entries of a strike at the goal's centre: [shot, margin, aim x, aim y]."""
    from airhockey.systems.shot_selection import DIRECT

    return [DIRECT, math.inf, *HitConfig().goal]


def _hit_state(skill, puck, v_puck, ee):
    """A hit skill's agent state with the puck (R), its velocity and the ee (R) set, the rest zero."""
    from airhockey.systems.observation_builder import agent_state_layout

    names = agent_state_layout(7)
    s = np.zeros(skill.view.size)
    s[0:2], s[2:4] = puck, v_puck
    s[names.index("ee_x") : names.index("ee_x") + 2] = ee
    return s


def test_hit_meeting_nearest_the_preferred_x_is_taken_instead_of_the_first():
    """A puck sliding toward our end can be met at several times; with ``meet_preferred_x`` the
    skill waits for the meeting whose puck lies nearest that x rather than taking the earliest."""
    from airhockey.systems.hit_skill import ADJUST
    from airhockey.systems.robot_frame import BASE_X

    first = HitSkill(7, 0.04815, 0.02, HitConfig(meet_preferred_x=None))
    preferred = HitSkill(7, 0.04815, 0.02, HitConfig(meet_preferred_x=0.95))
    assert HitConfig().meet_preferred_x == 0.95
    s = _hit_state(first, [BASE_X - 0.25, 0.05], [-0.4, 0.0], [0.75, 0.0])
    memory = first.start(s)
    assert memory[0] == ADJUST
    plans = {}
    for name, skill in (("first", first), ("preferred", preferred)):
        out, _, target = skill.meet(memory, 0, s)
        assert out[0] == WAIT
        point, _ = skill.meet_plan(s, out[1])
        plans[name] = (out[1], point[0])
    assert plans["preferred"][0] > plans["first"][0]  # a later meeting ...
    assert abs(plans["preferred"][1] - 0.95) < abs(plans["first"][1] - 0.95)  # ... nearer the preferred x
    assert abs(plans["preferred"][1] - 0.95) < 0.05


def test_hit_strike_through_contact_runs_from_the_ee_through_the_contact_point():
    """The meeting strike (``strike_through_contact``, the default) aims from where the ee is
    through the contact point (the mallet centre touching the puck at its meeting place, with the
    normal solved for a mallet coming from the ee), past it: an ee off the planned normal line is
    brought onto the puck, not sent along the stale line."""
    from airhockey.systems.robot_frame import BASE_X

    assert HitConfig().strike_through_contact
    skill = HitSkill(7, 0.04815, 0.02, HitConfig(meet_preferred_x=None))
    puck, v = np.array([BASE_X - 0.45, 0.10]), np.array([-0.3, 0.05])
    tau = 0.16  # inside the strike lead
    point, normal = skill.meet_plan(_hit_state(skill, puck, v, [0.0, 0.0]), tau)
    ee = point - (0.03165 + 0.04815 + 0.08) * normal + 0.02 * np.array([-normal[1], normal[0]])  # 2 cm off the line
    s = _hit_state(skill, puck, v, ee)
    memory = np.array([STRIKE, tau + 0.02, 0.0, 0.0, 0.0, 0.0, 0.0])
    out, _, target = skill.meet(memory, 3, s)
    assert out[0] == STRIKE
    point_ee, normal_ee = skill.meet_plan(s, tau, ee=ee)
    contact_point = point_ee - (0.03165 + 0.04815) * normal_ee
    to_target, to_contact = target - ee, contact_point - ee
    cross = to_target[0] * to_contact[1] - to_target[1] * to_contact[0]
    assert abs(cross) / np.linalg.norm(to_target) < 1e-6  # ee, contact point and target on one line
    assert np.linalg.norm(to_target) > np.linalg.norm(to_contact) + 0.2  # it runs on past the contact
    along = HitSkill(7, 0.04815, 0.02, HitConfig(meet_preferred_x=None, strike_through_contact=False))
    assert np.allclose(along.meet(memory, 3, s)[2], point + HitConfig().follow_through * normal)  # along the normal


@pytest.mark.parametrize("side", [-1.0, 1.0])
def test_hit_strike_normal_for_a_mallet_coming_from_the_ee_sends_the_puck_at_the_goal(side):
    """``meet_plan(..., ee=...)`` solves the contact normal for a mallet moving from the ee to the
    contact point (not along the normal): through the world's impact law the puck then leaves at
    the goal, where the normal solved for a strike along itself sends it degrees off."""
    from airhockey.diagrams.world import MakeWorld
    from airhockey.systems.robot_frame import BASE_X

    world = MakeWorld(load_scenario("iiwa"))
    impacts = world.puck_impacts
    mallet = impacts._mallets[0]
    config = HitConfig(puck_damping_rate=0.0, meet_max_lateral=1.0)
    skill = HitSkill(7, mallet.radius, 0.02, config, mallet_friction=mallet.friction)
    puck, v = np.array([BASE_X - 0.5, 0.15]), np.array([-0.25, 0.05])
    contact = 0.03165 + mallet.radius
    tau = 0.2
    along, n_along = skill.meet_plan(_hit_state(skill, puck, v, [0.0, 0.0]), tau)
    ee = along - n_along * (contact + 0.1) + side * 0.05 * np.array([-n_along[1], n_along[0]])
    point, n_ee = skill.meet_plan(_hit_state(skill, puck, v, ee), tau, ee=ee)
    assert np.allclose(point, along)
    goal = np.asarray(config.goal) - point
    goal_angle = math.atan2(goal[1], goal[0])

    def heading(n):
        w = point - contact * n - ee
        u = config.strike_speed * w / np.linalg.norm(w)
        p_T = point - np.array([BASE_X, 0.0])
        state = np.array([p_T[0], p_T[1], 0.0, v[0], v[1], 0.0])
        out, _, hit = impacts.resolve(
            state, [(mallet, p_T - n * (contact - 1e-4), u)], impacts.parameter_vector(linear_damping=0.0)
        )
        assert hit
        return math.degrees(math.remainder(math.atan2(out[1], out[0]) - goal_angle, 2 * math.pi))

    aimed, along_normal = heading(n_ee), heading(n_along)
    assert abs(aimed) < 0.3, (aimed, along_normal)
    assert abs(along_normal) > 1.5, (aimed, along_normal)


def test_hit_head_on_strike_profile_for_a_puck_coming_at_the_mallet():
    """A puck sliding at the mallet along the strike is waited for ``head_on_strike_run`` behind
    the contact point and struck ``head_on_strike_lead`` before the meeting; one moving away along
    it keeps ``strike_run`` and ``strike_lead``."""
    from airhockey.systems.robot_frame import BASE_X

    config = HitConfig(meet_preferred_x=None)
    skill = HitSkill(7, 0.04815, 0.02, config)
    contact = 0.03165 + 0.04815
    cases = (
        ([-0.35, 0.0], [0.65, 0.02], config.head_on_strike_run, config.head_on_strike_lead),
        ([0.35, 0.0], [0.80, 0.02], config.strike_run, config.strike_lead),
    )
    assert config.head_on_strike_run < config.strike_run and config.head_on_strike_lead < config.strike_lead
    for v, ee, run, lead in cases:
        s = _hit_state(skill, [BASE_X - 0.6, 0.0], v, ee)
        out, _, target = skill.meet(skill.start(s), 0, s)
        assert out[0] == WAIT, v
        point, normal = skill.meet_plan(s, out[1])
        assert np.allclose(target, point - normal * (contact + run)), v
        for tau, phase in ((lead + 0.005, WAIT), (lead - 0.005, STRIKE)):
            memory = np.array([WAIT, tau + 0.02, 0.0, 0.0, 0.0, *target])  # the next step's time left: tau
            assert skill.meet(memory, 1, s)[0][0] == phase, (v, tau)


@pytest.mark.slow
def test_the_game_agent_meets_a_puck_coming_at_the_mallet_near_its_top_speed():
    """Two hit-task starts (seed 0, noise on, the figure-8 opponent) whose first strike is a
    meeting of a puck coming at the mallet: from the game agent's 12 cm run at 10 m/s^2 the ee
    meets the puck above 1.3 m/s; from the task agents' 4 cm run at 8 m/s^2 below 1 m/s."""
    from airhockey.diagrams.harness.evaluation import MakeTaskWorld
    from airhockey.diagrams.harness.task_episodes import TaskEpisodes
    from airhockey.diagrams.hierarchical_agent import HierarchicalAgent, HierarchicalAgentConfig
    from airhockey.diagrams.world import WorldSimulation
    from airhockey.systems.noise_injector import NoiseModel

    game = HierarchicalAgentConfig()
    assert game.skills.hit.head_on_strike_run > HitConfig().head_on_strike_run
    short = dataclasses.replace(
        game,
        skills=dataclasses.replace(
            game.skills,
            hit=dataclasses.replace(
                game.skills.hit,
                head_on_strike_run=HitConfig().head_on_strike_run,
                head_on_strike_lead=HitConfig().head_on_strike_lead,
            ),
        ),
        diff_ik=game_diff_ik_at_skills_acceleration(),
    )
    world, chain = MakeTaskWorld("iiwa", NoiseModel(), opponent=True)
    sim = WorldSimulation(world, seed=0)
    episodes = TaskEpisodes("hit", "iiwa", 0)
    for config, fast in ((game, True), (short, False)):
        agent = HierarchicalAgent("iiwa", world.control_period, config)
        for k in (2, 10):
            record, _ = play_task_episode(world, sim, chain, agent, episodes, k)
            speed = record["ee_speed_at_contact"]
            assert speed is not None and (speed > 1.3 if fast else speed < 1.0), (k, fast, speed)


def test_hit_meets_a_puck_sliding_at_our_end_deeper_than_the_old_meeting_line():
    """A puck 0.17 m in front of the mallet at home, sliding at it at 0.3 m/s, can only be met
    0.3 s out, at R x 0.736: past the old meeting line (0.74) and, with the old 6 cm run, with
    the wait point too near our end (0.60). With the default line, reach and head-on run, the
    skill waits for it there, within the meeting region and the reach, instead of circling it
    into our end."""
    from airhockey.systems.robot_frame import BASE_X

    config = HitConfig()
    old = HitConfig(meet_line_x=0.74, meet_reach_x=0.60, head_on_strike_run=0.06, head_on_strike_lead=0.15)
    puck, v, ee = [0.82, 0.0], [-0.3, 0.0], [0.65, 0.0]
    assert puck[0] < BASE_X
    for hit, phase in ((config, WAIT), (old, None)):
        skill = HitSkill(7, 0.04815, 0.02, hit)
        s = _hit_state(skill, puck, v, ee)
        met = skill.meet(skill.start(s), 0, s)
        if phase is None:
            assert met is None
        else:
            memory, _, target = met
            assert memory[0] == phase and abs(memory[1] - 0.3) < 1e-9
            point, _ = skill.meet_plan(s, memory[1])
            assert config.meet_line_x <= point[0] < old.meet_line_x
            assert target[0] >= config.meet_reach_x
            assert np.isclose(target[0], point[0] - 0.03165 - 0.04815 - config.head_on_strike_run)


def test_a_long_head_on_run_falls_back_to_a_short_one_for_a_puck_sliding_at_our_end():
    """With a 12 cm head-on run the wait point behind a puck sliding at our end lies nearer our
    end than meet_reach_x and no meeting is planned; with ``head_on_fallback`` the skill meets it
    from the short run, and keeps that run while it waits. A puck met farther out keeps the long
    run."""
    contact = 0.03165 + 0.04815
    long = HitConfig(head_on_strike_run=0.12, head_on_strike_lead=0.19)
    both = dataclasses.replace(long, head_on_fallback=(0.04, 0.12))
    near, far = ([0.82, 0.0], [-0.3, 0.0]), ([1.0, 0.0], [-0.3, 0.0])
    skill = HitSkill(7, 0.04815, 0.02, long)
    s = _hit_state(skill, *near, [0.65, 0.0])
    assert skill.meet(skill.start(s), 0, s) is None
    skill = HitSkill(7, 0.04815, 0.02, both)
    for (puck, v), run in ((near, 0.04), (far, 0.12)):
        s = _hit_state(skill, puck, v, [0.65, 0.0])
        memory, _, target = skill.meet(skill.start(s), 0, s)
        assert memory[0] == WAIT, puck
        point, normal = skill.meet_plan(s, memory[1])
        assert np.allclose(target, point - normal * (contact + run)), puck
        assert target[0] >= both.meet_reach_x
        # the next step, the same puck a step on: the same profile
        s_next = _hit_state(skill, np.add(puck, 0.02 * np.array(v)), v, target)
        memory_next, _, target_next = skill.meet(memory, 1, s_next)
        point, normal = skill.meet_plan(s_next, memory_next[1])
        assert np.allclose(target_next, point - normal * (contact + run)), puck
    for bad in ((0.04,), (-0.01, 0.1), (0.04, 0.0), [0.04, 0.12]):
        with pytest.raises(ValueError, match="head_on_fallback"):
            HitConfig(head_on_fallback=bad)


@pytest.mark.slow
def test_hit_task_pucks_sliding_at_our_end_are_met_head_on_and_leave_fast():
    """Two hit-task starts (noise off), pucks in the hit region sliding at our end at 0.32-0.37
    m/s: met head-on, deeper than the old meeting line, they leave at well over 1.3 m/s; with the
    head-on strike off, the old line (0.80 m) and the old fixed 3 cm circle the mallet meets them
    at our end and they leave under 1.1 m/s, short of the goal's reach against the damping. The
    single-robot task. Whether both score is a matter of the aim: the faster second shot passes
    the mouth narrowly, so the test asks no more than the old rules' count of goals."""
    import dataclasses

    from airhockey.diagrams.harness.evaluation import Evaluate
    from airhockey.diagrams.harness.task_episodes import TaskEpisodes, TaskStart
    from airhockey.diagrams.hierarchical_agent import HierarchicalAgent, HierarchicalAgentConfig

    # the puck in T: x, y, yaw, x_dot, y_dot, yaw rate
    starts = ([-0.5854, -0.0720, 0.0, -0.3743, 0.0111, -0.4636], [-0.5905, -0.2242, 0.0, -0.3160, 0.0024, -1.898])

    class SlidingAtUs(TaskEpisodes):
        def start(self, episode):
            return TaskStart(np.array(starts[episode]))

    def agent(hit):
        def make(kind):
            config = HierarchicalAgentConfig.for_task("hit")
            return HierarchicalAgent(
                kind, 0.02, dataclasses.replace(config, skills=dataclasses.replace(config.skills, hit=hit))
            )

        return make

    scores = {}
    for name, hit in (
        ("head-on", HitConfig()),
        ("old", HitConfig(head_on_strike_run=None, meet_line_x=0.80, circle_clearance=0.03, max_run=None)),
    ):
        scores[name] = Evaluate(
            "hit",
            agent=agent(hit),
            episodes=2,
            noise=False,
            show_progress=False,
            task_episodes=SlidingAtUs("hit", "iiwa", 0),
            opponent=False,
        )
    fast, slow = scores["head-on"]["strikes"], scores["old"]["strikes"]
    assert fast["episodes_struck"] == 2 and fast["puck_speed_after"]["median"] >= 1.3, fast
    assert slow["puck_speed_after"]["max"] < 1.1, slow
    assert scores["head-on"]["success_rate"] >= scores["old"]["success_rate"], scores


def test_hit_follows_through_only_after_a_planned_strike():
    """A contact while accelerating or striking starts the follow-through (FINAL); one while the
    mallet is still circling or waiting (the puck ran into it) does not, with
    ``unplanned_follow_through`` off (the default): the skill plans on from the new puck motion."""
    from airhockey.systems.hit_skill import ACCELERATE, ADJUST, FINAL
    from airhockey.systems.robot_frame import BASE_X

    assert not HitConfig().unplanned_follow_through
    puck, ee = [BASE_X - 0.5, 0.0], [BASE_X - 0.5 - 0.09, 0.0]
    for unplanned in (False, True):
        skill = HitSkill(7, 0.04815, 0.02, HitConfig(unplanned_follow_through=unplanned))
        s = _hit_state(skill, puck, [0.0, 0.0], ee)
        s[skill.view._contact] = 1.0
        for phase in (ADJUST, WAIT, ACCELERATE, STRIKE):
            memory = np.array([phase, 0.3, math.pi, 0.0, 0.0, *ee, *_direct_shot()])
            out, _, _ = skill.act(memory, 2, s)
            follows = phase in (ACCELERATE, STRIKE) or unplanned
            assert (out[0] == FINAL) == follows, (unplanned, phase, out[0])


def test_hit_brakes_the_arm_after_the_follow_through_before_it_is_done():
    """After ``final_steps`` of follow-through the target is the ee itself (the DiffIK stops the
    arm), and the skill is done once the ee is slower than ``brake_speed`` or after
    ``brake_max_steps`` more steps; with the brake off it is done at the end of the follow-through."""
    from airhockey.systems.hit_skill import FINAL
    from airhockey.systems.observation_builder import agent_state_layout
    from airhockey.systems.robot_frame import BASE_X

    config = HitConfig()
    assert (config.final_steps, config.brake_speed, config.brake_max_steps) == (5, 0.2, 15)
    skill = HitSkill(7, 0.04815, 0.02, config)
    ee, aim = np.array([BASE_X - 0.3, -0.28]), np.array([BASE_X - 0.06, -0.23])
    memory = np.array([FINAL, 0.0, 0.0, 0.0, 0.0, *aim, *_direct_shot()])
    vx = agent_state_layout(7).index("ee_vx")

    def state(ee_speed):
        s = _hit_state(skill, [BASE_X - 0.2, -0.25], [0.9, 0.2], ee)
        s[vx] = ee_speed
        return s

    fast, slow = state(0.6), state(0.1)
    assert np.allclose(skill.act(memory, 2, fast)[2], aim)  # following through
    assert not skill.finished(memory, 4, slow)
    assert np.allclose(skill.act(memory, 5, fast)[2], ee)  # braking: hold the ee
    assert not skill.finished(memory, 5, fast) and not skill.finished(memory, 19, fast)
    assert skill.finished(memory, 5, slow) and skill.finished(memory, 20, fast)
    off = HitSkill(7, 0.04815, 0.02, HitConfig(brake_speed=None))
    assert off.finished(memory, 5, fast) and np.allclose(off.act(memory, 7, fast)[2], aim)


def test_hit_lets_a_puck_drift_off_a_long_rim_before_striking_it():
    """With ``wall_wait_y`` the polar law keeps adjusting while a puck beyond it drifts off its
    rim, and strikes a puck there that stays (or moves toward the rim); the default never waits.
    No meeting is planned beyond it either."""
    from airhockey.systems.hit_skill import ACCELERATE, ADJUST
    from airhockey.systems.robot_frame import BASE_X

    puck = np.array([BASE_X - 0.5, 0.47])
    goal = np.array(HitConfig().goal)
    waiting = HitSkill(7, 0.04815, 0.02, HitConfig(meet=False, wall_wait_y=0.44))
    default = HitSkill(7, 0.04815, 0.02, HitConfig(meet=False))
    for skill, v, expected in (
        (waiting, [0.0, -0.1], ADJUST),
        (waiting, [0.0, 0.0], ACCELERATE),
        (waiting, [0.0, 0.1], ACCELERATE),
        (default, [0.0, -0.1], ACCELERATE),
    ):
        # the ee behind the puck's predicted place on the line to the goal (aligned)
        ahead = skill.predicted_puck(_hit_state(skill, puck, v, puck - [0.15, 0.0]))
        ee = ahead - 0.15 * (goal - ahead) / np.linalg.norm(goal - ahead)
        s = _hit_state(skill, puck, v, ee)
        out, _, _ = skill.act(skill.start(s), 45, s)  # past min_adjust_steps
        assert out[0] == expected, (skill.config.wall_wait_y, v, out[0])
    meeting = {}
    for name, config in (("waiting", HitConfig(wall_wait_y=0.44)), ("default", HitConfig())):
        skill = HitSkill(7, 0.04815, 0.02, config)
        meeting[name] = skill.meet_plan(_hit_state(skill, [BASE_X - 0.2, 0.45], [-0.4, 0.0], ee), 0.5)
    assert meeting["waiting"] is None and meeting["default"] is not None
    with pytest.raises(ValueError, match="wall_wait_y must be finite and > 0"):
        HitConfig(wall_wait_y=0.0)
    with pytest.raises(ValueError, match="wall_wait_speed must be finite and >= 0"):
        HitConfig(wall_wait_speed=-0.1)


def test_hit_waits_before_striking_a_slow_puck_but_not_a_moving_one():
    """Aligned behind a puck slower than ``min_adjust_speed``, the polar law keeps adjusting until
    ``min_adjust_steps`` control steps have passed (more filtered samples of the puck's place);
    one moving faster is struck as soon as it is aligned."""
    from airhockey.systems.hit_skill import ACCELERATE, ADJUST
    from airhockey.systems.robot_frame import BASE_X

    config = HitConfig(meet=False)
    assert config.min_adjust_steps == 40 and config.min_adjust_speed == 0.2
    skill = HitSkill(7, 0.04815, 0.02, config)
    puck = np.array([BASE_X - 0.5, 0.0])
    ee = puck - np.array([0.15, 0.0])  # right behind it on the line to the goal
    for v, steps, expected in (([0.05, 0.0], 10, ADJUST), ([0.05, 0.0], 39, ACCELERATE), ([0.3, 0.0], 0, ACCELERATE)):
        s = _hit_state(skill, puck, v, ee)
        out, _, _ = skill.act(skill.start(s), steps, s)
        assert out[0] == expected, (v, steps, out[0])


def test_hit_meeting_plan_predicts_rim_bounces_by_the_scenarios_law():
    """The meeting plan's puck comes off a side rim by the law the skill is given (through
    ``SkillConfigs.impact_law``), not by an elastic reflection: a softer rim's puck is met
    nearer the rim and slower across."""
    from airhockey.systems.policy_skill import slide_for
    from airhockey.systems.puck_impacts import ImpactLaw
    from airhockey.systems.robot_frame import BASE_X

    config = HitConfig(meet_preferred_x=None, meet_max_lateral=1.0)
    puck, v = np.array([BASE_X - 0.1, 0.35]), np.array([-0.6, 0.8])  # toward the left rim, then our half
    tau = 0.5
    soft = ImpactLaw(rim_restitution=0.5, rim_restitution_drop=0.0)
    plans = {}
    for name, law in (("default", ImpactLaw()), ("soft", soft)):
        skill = MakeSkill(Skill.HIT, "iiwa", 0.02, SkillConfigs(hit=config, impact_law=law, use_shipped_theta=False))
        s = _hit_state(skill, puck, v, [0.0, 0.0])
        point, v_meet = slide_for(puck, v, tau, damping=config.puck_damping_rate, law=law)
        assert v_meet[1] < 0  # it has bounced
        plan = skill._meet_plan(s, tau)
        assert plan is not None
        assert np.allclose(plan[0], point) and np.allclose(plan[2], v_meet)
        plans[name] = plan
    assert plans["soft"][0][1] > plans["default"][0][1] + 0.02
    assert abs(plans["soft"][2][1]) < abs(plans["default"][2][1])


@pytest.mark.slow
def test_the_hit_skill_s_strike_speed_cap_holds_the_ee_below_it_in_the_hit_task():
    """HitConfig.max_strike_speed: in the hit task's world (the figure-8 opponent, noise off), the
    ee moves no faster than the cap while the hit skill drives it, and strikes at about that speed;
    the same episodes without the cap run the ee well past it."""
    from airhockey.diagrams.harness.evaluation import MakeTaskWorld, RunTaskEpisode
    from airhockey.diagrams.harness.task_episodes import TaskEpisodes
    from airhockey.diagrams.hierarchical_agent import HierarchicalAgent, HierarchicalAgentConfig
    from airhockey.diagrams.world import WorldSimulation

    world, chain = MakeTaskWorld("iiwa", NoiseModel.off(), opponent=True)
    sim = WorldSimulation(world, seed=0)
    tasks = TaskEpisodes("hit", "iiwa", 0)
    base = HierarchicalAgentConfig.for_task("hit")

    def peak_hit_speed(caps):
        hit = dataclasses.replace(base.skills.hit, max_strike_speed=caps)
        config = dataclasses.replace(base, skills=dataclasses.replace(base.skills, hit=hit))
        agent = HierarchicalAgent("iiwa", world.control_period, config)
        peaks = []
        for k in range(3):
            seen = {"ee": None, "peak": 0.0}

            def on_step(step, context):
                ee = world.ee_position(context, "home")[:2]
                if seen["ee"] is not None and agent.active_skill == Skill.HIT:
                    seen["peak"] = max(seen["peak"], float(np.linalg.norm(ee - seen["ee"])) / world.control_period)
                seen["ee"] = ee

            RunTaskEpisode(sim, chain, agent, tasks, k, 0, fixed_step_time=0.001, on_step=on_step)
            peaks.append(seen["peak"])
        return np.array(peaks)

    capped = peak_hit_speed({"iiwa": 0.9, "planar": 0.5})
    assert np.all(capped <= 0.9 * 1.1) and np.all(capped >= 0.8), capped
    assert np.all(peak_hit_speed({"planar": 0.5}) > 1.1), "without an iiwa cap the strikes are faster"


@pytest.mark.parametrize("speeds", [{"iiwa": 0.0}, {"iiwa": -1.0}, {"iiwa": math.inf}, {"iiwa": True}, [1.0]])
def test_a_bad_strike_speed_cap_is_rejected(speeds):
    with pytest.raises(ValueError, match="max_strike_speed"):
        HitConfig(max_strike_speed=speeds)
