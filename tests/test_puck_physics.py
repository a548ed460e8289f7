"""The puck's impact law and free sliding, measured in the running world (SPEC section 2)."""

import math

import numpy as np
import pytest
from conftest import EeKinematics, advance_ms, ee_path_commands, make_sim, place_puck, record_puck_ms

from airhockey.systems.puck_impacts import ImpactLaw

R = 0.03165
W, L, G = 0.519, 0.974, 0.125


@pytest.fixture(scope="module")
def sim():
    # One planar arm at the home end; its mallet sits near x = -0.86, far from these shots.
    return make_sim("planar")


def first_reversal(states, axis):
    """Velocity along ``axis`` just before and just after its first sign change (1 ms samples)."""
    v = states[:, 3 + axis]
    k = int(np.argmax(np.sign(v[1:]) != np.sign(v[:-1])))
    assert np.sign(v[k + 1]) != np.sign(v[k]), "no bounce recorded"
    return states[k], states[k + 1]


LAW = ImpactLaw()  # the world's default law (the scenarios do not override it)


def bounce_off_top_rim(sim, speed, incidence_deg, spin=0.0, clearance=0.01, phase=0.0):
    """Puck states just before and after its bounce off the +y rim, launched ``clearance`` from it
    (so that it arrives with nearly its launch speed and spin) at ``incidence_deg`` from the
    normal, moving in +x along the rim."""
    a = math.radians(incidence_deg)
    place_puck(sim, 0.0, W - R - clearance - phase, vx=speed * math.sin(a), vy=speed * math.cos(a), yaw_rate=spin)
    _, states = record_puck_ms(sim, 0.2)
    return first_reversal(states, axis=1)


@pytest.mark.parametrize("speed", [0.5, 1.0, 1.5])
@pytest.mark.parametrize("incidence", [20, 45, 70])
def test_rim_restitution_up_to_1_5_m_s_is_the_measured_0_740_to_0_743(sim, speed, incidence):
    before, after = bounce_off_top_rim(sim, speed, incidence)
    e = -after[4] / before[4]
    assert abs(e - 0.7415) <= 0.01, e  # SPEC 2, side by side: 0.740-0.743
    assert abs(e - LAW.rim_e(math.hypot(before[3], before[4]))) <= 1e-9


@pytest.mark.parametrize("incidence", [20, 45, 70])
def test_rim_restitution_at_3_m_s_is_the_measured_0_718_to_0_723(sim, incidence):
    before, after = bounce_off_top_rim(sim, 3.0, incidence, clearance=0.01)
    e = -after[4] / before[4]
    assert abs(e - 0.7205) <= 0.01, e  # SPEC 2, side by side: 0.718-0.723
    assert abs(e - LAW.rim_e(math.hypot(before[3], before[4]))) <= 1e-9


@pytest.mark.parametrize("speed", [0.5, 1.0, 2.0, 4.0, 5.0])
def test_normal_rim_bounce_follows_configured_restitution(sim, speed):
    for phase in range(4):  # different impact phases within the 1 ms step
        place_puck(sim, 0.4, 0.0 + phase * 0.00031, vy=speed)
        _, states = record_puck_ms(sim, 0.2 + 0.6 / speed)
        before, after = first_reversal(states, axis=1)
        e = -after[4] / before[4]
        assert abs(e - LAW.rim_e(abs(before[4]))) <= 0.02, (speed, phase, e)
        assert abs(after[3]) < 1e-9  # no tangential velocity appears
        assert abs(after[5]) < 1e-9  # nor spin


def test_restitution_is_a_parameter():
    sim = make_sim("planar", "puck: {rim_restitution: 0.6, rim_restitution_drop: 0.0}")
    place_puck(sim, 0.4, 0.0, vy=2.0)
    _, states = record_puck_ms(sim, 0.5)
    before, after = first_reversal(states, axis=1)
    assert abs(-after[4] / before[4] - 0.6) <= 0.02


@pytest.mark.parametrize("incidence", [20, 45, 70])
@pytest.mark.parametrize("speed", [0.5, 1.5, 3.0])
def test_spinless_oblique_bounce_keeps_0_85_and_spins_in_the_rolling_sense(sim, speed, incidence):
    before, after = bounce_off_top_rim(sim, speed, incidence, clearance=0.003)
    assert abs(before[5]) < 1e-12
    assert abs(after[3] / before[3] - 0.8525) <= 0.03  # SPEC 2: 0.846-0.859
    # Rolling sense along the +y rim: the contact point (above the centre) is at rest when
    # v_x - omega r = 0, so a puck moving in +x spins counter-clockwise (omega > 0).
    assert abs(after[5] * R / before[3] - 0.308) <= 0.03  # SPEC 2: 0.306-0.310


@pytest.mark.parametrize("spin,ratio,spin_after", [(-10.0, 0.804, 3.2), (10.0, 0.897, 16.6)])
def test_incoming_spin_changes_the_bounce_as_measured(sim, spin, ratio, spin_after):
    """1.5 m/s at 45 deg with -10 / +10 rad/s (positive: the rolling sense of this bounce, which
    SPEC's figures use): the challenge's world gives ratios 0.804 / 0.897 and spins 3.2 / 16.6."""
    before, after = bounce_off_top_rim(sim, 1.5, 45.0, spin=spin, clearance=0.002)
    assert abs(before[5] - spin) <= 0.05
    assert abs(after[3] / before[3] - ratio) <= 0.03, after[3] / before[3]
    assert abs(after[5] - spin_after) <= 1.0, after[5]
    assert abs(-after[4] / before[4] - 0.7415) <= 0.01


def test_rim_friction_bounds_the_tangential_impulse():
    # A grazing bounce (89 deg) needs more tangential impulse than mu = 0.2 times the normal one.
    sim = make_sim("planar", "puck: {rim_friction: 0.2}")
    before, after = bounce_off_top_rim(sim, 2.0, 89.0, clearance=0.001)
    J_n = 0.010 * (after[4] - before[4])
    J_t = 0.010 * (after[3] - before[3])
    assert abs(J_t) == pytest.approx(0.2 * abs(J_n), rel=1e-6)
    assert after[3] / before[3] > 0.85


@pytest.mark.parametrize("heading_deg", [90, 60, 30, 12, 0, -20, -45, -80, -100, -150, 170, 178])
def test_no_tunnelling_at_10_m_s(sim, heading_deg):
    a = math.radians(heading_deg)
    place_puck(sim, 0.3, 0.1, vx=10 * math.cos(a), vy=10 * math.sin(a))
    _, states = record_puck_ms(sim, 0.6)
    posts = np.array([[L, G], [L, -G], [-L, G], [-L, -G]])
    for s in states:
        x, y = s[0], s[1]
        if abs(x) > L:  # in a goal: it must have gone through a mouth
            assert abs(y) < G, (heading_deg, s)
            break
        assert abs(y) + R - W <= 0.002, (heading_deg, s)
        if abs(y) >= G:
            assert abs(x) + R - L <= 0.002, (heading_deg, s)
        assert np.min(np.hypot(posts[:, 0] - x, posts[:, 1] - y)) >= R - 0.002, (heading_deg, s)


def test_free_slide_decays_exponentially(sim):
    v0 = 0.3
    place_puck(sim, -0.25, 0.0, vx=v0, yaw_rate=2.0)
    t0 = sim.time
    times, states = record_puck_ms(sim, 2.0)
    expected = v0 * np.exp(-0.5 * (times - t0))
    ratio = np.hypot(states[:, 3], states[:, 4]) / expected
    assert np.max(np.abs(ratio - 1)) < 0.01
    spin = states[:, 5] / (2.0 * np.exp(-0.4 * (times - t0)))
    assert np.max(np.abs(spin - 1)) < 0.01


def test_puck_physics_can_change_per_episode_in_the_context():
    sim = make_sim("planar")
    sim.world.SetPuckPhysics(sim.context, rim_restitution=0.65, linear_damping=0.0075)
    place_puck(sim, 0.0, 0.0, vy=1.0)
    t0 = sim.time
    times, states = record_puck_ms(sim, 0.8)
    # Damping 0.0075 N s/m on 10 g: speed decays as exp(-0.75 t), in the plant and in the law.
    k = 300
    before_bounce = states[:k][states[:k, 4] > 0]
    assert np.allclose(before_bounce[:, 4], np.exp(-0.75 * (times[: len(before_bounce)] - t0)), rtol=1e-3)
    before, after = first_reversal(states, axis=1)
    assert abs(-after[4] / before[4] - (0.65 - 0.7415 + LAW.rim_e(1.0))) <= 0.02
    with pytest.raises(ValueError, match="unknown puck physics parameter"):
        sim.world.SetPuckPhysics(sim.context, restitution=0.5)


@pytest.mark.parametrize("case", ["end wall, head-on", "long rim, 30 deg", "corner, diagonal"])
def test_a_puck_pressed_into_a_rim_by_a_mallet_stays_slow_and_on_the_table(case):
    """A mallet (kinematic: it goes where the arm takes it) that keeps pushing a puck into a rim
    squeezes it. The puck may slide out along the rim but not rebound between the two: applied one
    after the other, the two laws sent such a puck off at 30-58 m/s (the prepare's end-wall push).
    The world's law (PuckImpacts.resolve) stepped at 1 ms with the mallet advancing 0.2 m/s into
    the puck for 0.25 s (5 cm past touching); the old law, in the same loop: 36.8, 1.18 and
    34.3 m/s."""
    from airhockey.diagrams.scenario import load_scenario
    from airhockey.diagrams.world import MakeWorld

    world = MakeWorld(load_scenario("iiwa"))
    impacts = world.puck_impacts
    mallet = impacts._mallets[0]
    contact = R + mallet.radius
    params = impacts.parameter_vector()
    puck, heading = {
        "end wall, head-on": ((-L + R, -0.2), 180.0),
        "long rim, 30 deg": ((-0.5, -W + R), -60.0),
        "corner, diagonal": ((-L + R, -W + R), -135.0),
    }[case]
    a = math.radians(heading)
    push = np.array([math.cos(a), math.sin(a)])  # the mallet's motion, into the rim(s)
    p = np.array(puck, float)
    p_m = p - contact * push
    v_m = 0.2 * push
    state = np.array([p[0], p[1], 0.0, 0.0, 0.0, 0.0])
    dt, hits, top = 0.001, 0, 0.0
    for _ in range(250):
        v, w, hit = impacts.resolve(state, [(mallet, p_m, v_m)], params)
        hits += hit
        state[0:2] += dt * v
        state[3:5], state[5] = v, w
        p_m = p_m + dt * v_m
        top = max(top, float(np.hypot(*v)))
        assert abs(state[1]) <= W - R + 1e-6 and abs(state[0]) <= L - R + 1e-6, (case, state)
    assert hits > 0
    if case == "long rim, 30 deg":
        # it slides out along the rim at the least speed that keeps it clear of the mallet:
        # 0.2 m/s along the line of centres, 60 deg off the rim: 0.2 / cos(60 deg) = 0.4 m/s
        assert abs(top - 0.4) <= 0.02 and abs(state[3] - 0.4) <= 0.02, (case, top, state)
        assert state[0] - puck[0] >= 0.09
    else:  # head-on or in a corner it has nowhere to go
        assert top <= 0.05, (case, top)


def drive_mallet(scenario, path, duration, puck_T, side="home"):
    """Runs the world with the ee following ``path(t) -> (p_R, v_R)`` and the puck at rest at
    ``puck_T``; returns per ms (mallet velocity before the step, puck state after it)."""
    sim = make_sim(scenario)
    world = sim.world
    robot = world.robot(side)
    commands = ee_path_commands(world, side, path, duration)
    place_puck(sim, puck_T[0], puck_T[1])
    frame = world.plant.GetFrameByName(robot.spec.ee_frame, robot.model_instance)
    plant_context = world.plant.GetMyContextFromRoot(sim.context)
    mallet_v, puck = [], []
    for command in commands:
        world.SetCommand(sim.context, side, command)
        for _ in range(world.scenario.steps_per_control):
            mallet_v.append(frame.CalcSpatialVelocityInWorld(plant_context).translational()[:2])
            advance_ms(sim)
            puck.append(world.puck_state(sim.context))
    return np.array(mallet_v), np.array(puck)


def strike_ratio(scenario, accel, touch_speed, top_speed, coast=0.0, lateral=0.0):
    """Puck speed 0.1 s after first touch over the mallet's speed at first touch, and the puck's
    spin then: the ee accelerates at ``accel`` along +x (R) from home to ``top_speed``; the puck
    waits where the mallet has ``touch_speed`` (``coast`` s after reaching it at constant speed),
    ``lateral`` off the line of motion."""
    sim = make_sim(scenario)
    robot = sim.world.robot("home")
    start = EeKinematics(sim.world, "home").position_R(robot.q_home)[:2]
    t_top = top_speed / accel

    def path(t):
        if t < t_top:
            return start + np.array([0.5 * accel * t * t, 0.0]), np.array([accel * t, 0.0])
        return start + np.array([0.5 * accel * t_top**2 + top_speed * (t - t_top), 0.0]), np.array([top_speed, 0.0])

    t_touch = touch_speed / accel + coast
    x_touch = path(t_touch)[0][0]
    puck_R = np.array([x_touch + robot.spec.mallet_radius + R, start[1] + lateral])
    mallet_v, puck = drive_mallet(scenario, path, t_touch + 0.3, robot.frame.point_to_table(puck_R))
    k = int(np.argmax(np.hypot(puck[:, 3], puck[:, 4]) > 1e-9))
    assert k > 0, "the mallet never reached the puck"
    touch = float(np.linalg.norm(mallet_v[k]))
    assert abs(touch - touch_speed) <= 0.05 * touch_speed, touch  # the arm drove as asked
    later = puck[k + 100]
    return float(np.hypot(later[3], later[4])) / touch, float(later[5])


@pytest.mark.parametrize("scenario", ["planar", "iiwa"])
def test_accelerating_central_strike_gives_1_53_times_the_first_touch_speed(scenario):
    """SPEC 2: the reference's soft contact lasts 17-19 ms while the mallet keeps accelerating
    (about 11 % on a strike); 0.1 s after first touch the puck moves at 1.53x the mallet's speed at
    first touch. Here the mallet touches at 1 m/s accelerating at 6 m/s^2 (11 % over 18 ms)."""
    ratio, spin = strike_ratio(scenario, accel=6.0, touch_speed=1.0, top_speed=1.3)
    assert abs(ratio - 1.53) <= 0.03, ratio
    assert abs(spin) < 0.05


@pytest.mark.parametrize("scenario", ["planar", "iiwa"])
@pytest.mark.parametrize("speed", [0.2, 0.3, 0.45])
def test_slow_push_gives_1_32_times_the_mallet_speed(scenario, speed):
    """SPEC 2: a slow push (here at constant speed, 0.1 s after the ramp) gives 1.32x."""
    ratio, _ = strike_ratio(scenario, accel=3.0, touch_speed=speed, top_speed=speed, coast=0.1)
    assert abs(ratio - 1.32) <= 0.03, ratio


def push_across(scenario, speed, direction=(0.0, -1.0)):
    """A central push across the table (where the arm swings, so the mallet turns with the ee's
    yaw rate): the ee ramps up to ``speed`` in 0.1 s, then meets a resting puck. Returns the
    mallet's velocity and the puck's state per ms, and the first touch's index."""
    sim = make_sim(scenario)
    world, robot = sim.world, sim.world.robot("home")
    start = EeKinematics(world, "home").position_R(robot.q_home)[:2]
    d = np.array(direction)
    a = speed / 0.1

    def path(t):
        if t < 0.1:
            return start + d * 0.5 * a * t * t, d * a * t
        return start + d * (0.05 * speed + speed * (t - 0.1)), d * speed

    puck_R = start + d * (0.05 * speed + 0.03 + robot.spec.mallet_radius + R)
    mallet_v, puck = drive_mallet(scenario, path, 0.45, robot.frame.point_to_table(puck_R))
    k = int(np.argmax(np.hypot(puck[:, 3], puck[:, 4]) > 1e-9))
    assert k > 0, "the mallet never reached the puck"
    return mallet_v, puck, k


@pytest.mark.parametrize("speed", [0.3, 0.45])
@pytest.mark.parametrize("direction", [(0.0, -1.0), (0.0, 1.0)])
def test_a_push_leaves_about_1_4_rad_s_of_spin(speed, direction):
    """SPEC 2: a push leaves about 1.4 rad/s on the puck (issue 32's tolerance: +-1 rad/s). The
    iiwa's mallet turns with the ee's yaw rate and its slow soft contact returns the slip
    (mallet_tangential_restitution); the spin's sense follows the arm's swing."""
    _, puck, k = push_across("iiwa", speed, direction)
    later = puck[k + 100]
    assert abs(abs(later[5]) - 1.4) <= 1.0, later[5]
    assert math.copysign(1.0, later[5]) == -direction[1]
    assert abs(math.hypot(later[3], later[4]) / speed - 1.32) <= 0.03  # the push's ratio holds


def test_the_frictionless_planar_mallet_leaves_no_spin():
    _, puck, k = push_across("planar", 0.3)
    assert np.all(puck[k:, 5] == 0.0)


@pytest.mark.parametrize("beta", [0.0, 0.5, 1.0])
def test_the_mallets_tangential_impulse_returns_beta_of_the_slip_bounded_by_friction(beta):
    """The disc's contact point leaves with -beta of its slip (beta 0: it sticks) while the
    friction bound does not bind; a strike from mallet_fast_speed on sticks whatever beta."""
    law = ImpactLaw(mallet_tangential_restitution=beta)
    m, inertia = 0.010, 5e-6
    u_n, u_t = -0.3, 0.02
    J_n, J_t = law.mallet_impulse(u_n, u_t, 0.3, 1.0, R, m, inertia)
    slip_after = u_t + J_t / m + R * R * J_t / inertia  # v_t' - omega' r, omega' = -r J_t / I
    assert abs(slip_after + beta * u_t) <= 1e-12
    assert abs(J_n / m - (1 + law.mallet_e(0.3)) * 0.3) <= 1e-12
    _, J_fast = law.mallet_impulse(u_n, u_t, law.mallet_fast_speed, 1.0, R, m, inertia)
    assert abs(u_t + J_fast / m + R * R * J_fast / inertia) <= 1e-12
    _, J_bound = law.mallet_impulse(u_n, u_t, 0.3, 0.01, R, m, inertia)
    assert abs(J_bound) == pytest.approx(0.01 * J_n) and J_bound * u_t < 0


def prepare_push(angle_deg, gap=0.02, peak=0.45, end=0.2):
    """The baseline's PREPARE (SPEC 10): the iiwa pushes a resting puck ``gap`` from the -y long
    rim toward it (``angle_deg`` off the rim's normal), accelerating to ``peak`` and slowing to
    ``end`` m/s where the puck would touch the rim, then backs off. Puck states per ms."""
    sim = make_sim("iiwa")
    robot = sim.world.robot("home")
    home = EeKinematics(sim.world, "home").position_R(robot.q_home)[:2]
    puck_T = np.array([-0.6, -W + R + gap])
    a = math.radians(-90.0 + angle_deg)
    d = np.array([math.cos(a), math.sin(a)])
    start = robot.frame.point_to_robot(np.append(puck_T - d * (robot.spec.mallet_radius + R + 0.1), 0.0))[:2]
    length = 0.1 + gap
    t0, t_acc = 0.6, 0.1
    t_dec = 2 * (length - 0.5 * peak * t_acc) / (peak + end)

    def path(t):
        if t < t0:  # to the start, then wait
            s = min(t / (t0 - 0.1), 1.0)
            return home + (start - home) * (3 * s * s - 2 * s**3), np.zeros(2)
        t -= t0
        if t < t_acc:
            return start + d * 0.5 * peak * t * t / t_acc, d * peak * t / t_acc
        t -= t_acc
        if t < t_dec:
            acc = (end - peak) / t_dec
            return start + d * (0.5 * peak * t_acc + peak * t + 0.5 * acc * t * t), d * (peak + acc * t)
        back = min(t - t_dec, 0.15)
        return start + d * (length - 0.3 * back), (-0.3 * d if t - t_dec < 0.15 else np.zeros(2))

    _, puck = drive_mallet("iiwa", path, t0 + t_acc + t_dec + 0.6, puck_T)
    return puck


@pytest.mark.parametrize("angle", [0.0, 20.0])
def test_a_puck_pushed_into_the_long_rim_stops_there(angle):
    """SPEC 2: a puck squeezed by the mallet against a rim stops there (0.06 m/s in the reference);
    the rigid laws one after the other bounced it between the two and it came back at 0.36 m/s
    (this push at 20 deg, before the squeeze held over the contact time)."""
    puck = prepare_push(angle)
    end = puck[-1]
    assert np.max(np.hypot(puck[:, 3], puck[:, 4])) > 0.25  # it was pushed
    assert math.hypot(end[3], end[4]) <= 0.1, end
    assert end[1] - (-W + R) <= 0.01, end  # at the rim


@pytest.mark.parametrize("scenario", ["planar", "iiwa"])
@pytest.mark.parametrize("offset", [0.0, 0.04, -0.07])
def test_no_tunnelling_through_a_mallet_at_10_m_s(scenario, offset):
    sim = make_sim(scenario)
    world, robot = sim.world, sim.world.robot("home")
    frame = world.plant.GetFrameByName(robot.spec.ee_frame, robot.model_instance)
    plant_context = world.plant.GetMyContextFromRoot(sim.context)
    mallet = frame.CalcPoseInWorld(plant_context).translation()[:2]
    place_puck(sim, mallet[0] + 0.5, mallet[1] + offset, vx=-10.0)
    hold = robot.hold_home_command
    closest = np.inf
    for _ in range(5):
        world.SetCommand(sim.context, "home", hold)
        for _ in range(world.scenario.steps_per_control):
            advance_ms(sim)
            p_m = frame.CalcPoseInWorld(plant_context).translation()[:2]
            p = world.puck_state(sim.context)[:2]
            closest = min(closest, float(np.hypot(*(p - p_m))))
    assert closest >= R + robot.spec.mallet_radius - 0.002, closest
    vx = world.puck_state(sim.context)[3]
    # a central hit bounces it back; a glancing one turns it aside, most of its speed at us gone
    assert vx > 0 if offset == 0.0 else vx > -0.3 * 10.0, vx


@pytest.mark.parametrize("spin", [0.0, 10.0])
def test_the_skills_slide_prediction_follows_the_world_through_two_rim_bounces(sim, spin):
    """``slide_for`` (the hit skill's meeting plan) predicts the puck where the world takes it,
    across two side-rim bounces by the law, also with incoming spin."""
    from airhockey.systems.policy_skill import slide_for

    start, velocity = np.array([-0.5, 0.1]), np.array([0.8, 2.0])
    place_puck(sim, *start, vx=velocity[0], vy=velocity[1], yaw_rate=spin)
    times, states = record_puck_ms(sim, 1.3)
    bounces = int(np.sum(np.sign(states[1:, 4]) != np.sign(states[:-1, 4])))
    assert bounces == 2
    for k in (299, 699, 1299):
        t = times[k] - (times[0] - 0.001)
        p, v = slide_for(start, velocity, t, damping=0.5, law=LAW, spin=spin)
        assert np.hypot(*(p - states[k, :2])) <= 0.005, (t, p, states[k, :2])  # an elastic fold: 4-45 cm
        assert np.hypot(*(v - states[k, 3:5])) <= 0.02, (t, v, states[k, 3:5])


def test_a_long_rim_bounce_in_table_axes_is_the_rim_law_in_that_rim_s_frame():
    """Toward +y the rim's inward normal is -y and its tangent +x; toward -y, +y and -x: the
    table-axes bounce is ``rim_bounce`` there, mirrored between the two rims."""
    law = ImpactLaw()
    r = 0.03165
    v_n, v_t, w = law.rim_bounce(-1.0, 1.5, 4.0, r)
    assert law.long_rim_bounce(1.5, 1.0, 4.0, r) == (v_t, -v_n, w)
    assert law.long_rim_bounce(-1.5, -1.0, 4.0, r) == (-v_t, v_n, w)


@pytest.mark.parametrize("drift", [0.0, 0.5, 1.0])
def test_a_glancing_hit_pushes_along_the_line_of_centres_after_the_slide_over_the_contact(drift):
    """A fast puck met by a mallet swept across its path: the frictionless (planar) mallet's
    impulse is along the line of centres as it lies after the puck has slid along the mallet for
    mallet_normal_drift of the contact time, not along the first touch's; a head-on hit, with no
    slide, keeps its normal."""
    world = make_sim("planar").world
    impacts = world.puck_impacts
    spec = impacts._mallets[0]
    law = ImpactLaw(mallet_normal_drift=drift)
    params = impacts.parameter_vector(**{k: v for k, v in vars(law).items()})
    v_puck, v_mallet = np.array([-2.0, 0.0]), np.array([0.0, 0.8])
    contact = R + spec.radius
    for angle, sweep in ((math.radians(30.0), v_mallet), (0.0, np.zeros(2))):
        n_touch = np.array([math.cos(angle), math.sin(angle)])  # from the mallet's centre to the puck's
        p = np.array([-0.3, 0.0])
        p_m = p - (contact + 1e-4) * n_touch
        v_after, _, hit = impacts.resolve(np.array([p[0], p[1], 0.0, *v_puck, 0.0]), [(spec, p_m, sweep)], params)
        assert hit
        rel = v_puck - sweep
        d_mid = (p - p_m) + drift * law.contact_time * (rel - (rel @ n_touch) * n_touch)
        n_mid = d_mid / np.linalg.norm(d_mid)
        dv = v_after - v_puck
        assert abs(dv[0] * n_mid[1] - dv[1] * n_mid[0]) <= 1e-9 * np.linalg.norm(dv)  # along n_mid
        assert dv @ n_mid > 0
        if not sweep.any():
            assert np.allclose(n_mid, n_touch)
