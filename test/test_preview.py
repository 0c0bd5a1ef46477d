"""The preview feed-forward's planner (robust_tracker.control.preview): pure numpy, no rclpy."""
import dataclasses
import math

import numpy as np
import pytest

from robust_tracker.config import config_path
from robust_tracker.control.preview import PreviewError, PreviewPlanner
from robust_tracker.reference.trajectories import Trajectory, builtin_trajectory
from robust_tracker.sim.robot import load_robot_limits
from robust_tracker.sim.simulator import PioneerSimulator, band_time

PIONEER = load_robot_limits()
P2OS = load_robot_limits(config_path('pioneer3dx_p2os.yaml'))


def _references(trajectory, time, planner):
    times = time + planner.period * np.arange(1, planner.steps + 1)
    x, y, _, _, _ = trajectory.sample(times)
    return x, y


def _open_loop(limits, trajectory, horizon=2.0, settle=5.0):
    """The plan's first commands alone drive the simulator (no feedback): the true poses and
    the planner's nominal poses at every period, the commands and the reference."""
    planner = PreviewPlanner(limits, 0.1, horizon)
    planner.reset(trajectory.initial_pose())
    simulator = PioneerSimulator(limits, pose=trajectory.initial_pose())
    t0 = float(trajectory.t[0])
    true, nominal, commands, reference = [], [], [], []
    for k in range(int((trajectory.duration + settle) / 0.1)):
        time = t0 + 0.1 * k
        v, w = planner.plan(*_references(trajectory, time, planner))
        true.append(simulator.pose)
        nominal.append(planner.pose)
        commands.append((v, w))
        reference.append(trajectory.sample(time)[:2])
        simulator.command(v, w, simulator.time)
        for _ in range(5):
            simulator.step(0.02)
        planner.advance()
    return (np.array(true), np.array(nominal), np.array(commands), np.array(reference),
            planner)


@pytest.mark.parametrize('limits', [PIONEER, P2OS], ids=['pioneer2dx', 'pioneer3dx_p2os'])
def test_the_nominal_base_is_the_simulated_base(limits):
    """The planner's model (lag, fractional delay, gains, limits) predicts the simulator: its
    first commands alone, replayed in PioneerSimulator, keep the real robot within a millimetre
    of the planner's nominal pose over the whole abrupt path, corners included."""
    true, nominal, commands, _, _ = _open_loop(limits, builtin_trajectory('abrupt'))
    gap = np.hypot(true[:, 0] - nominal[:, 0], true[:, 1] - nominal[:, 1])
    assert gap.max() < 1e-3, gap.max()
    assert np.all(commands[:, 0] >= 0.0)
    assert np.all(commands[:, 0] <= limits.max_linear_velocity + 1e-12)
    assert np.all(np.abs(commands[:, 1]) <= limits.max_angular_velocity + 1e-12)


def test_the_plan_tracks_the_abrupt_path_far_better_than_the_reference_allows():
    """Open loop (no feedback at all) the plan follows the abrupt path of Figs. 10-11, whose
    corners no base can follow, within 20 mm RMS (the physical limit is 14.7 mm; the H-infinity
    tracker with the one-lag feed-forward 36 mm) and ends within 15 mm of the goal (planning
    forward only it cannot back up the last centimetre: the tracker's arrival does that)."""
    trajectory = builtin_trajectory('abrupt')
    true, _, _, reference, _ = _open_loop(PIONEER, trajectory)
    error = np.hypot(true[:, 0] - reference[:, 0], true[:, 1] - reference[:, 1])
    assert math.sqrt(np.mean(error ** 2)) < 0.020
    xf, yf, _ = trajectory.final_pose()
    assert math.hypot(true[-1, 0] - xf, true[-1, 1] - yf) < 0.015


def test_a_line_at_constant_speed_is_followed_exactly_once_settled():
    """A straight line at 0.3 m/s from rest on its start: after the start-up the nominal base
    is on the reference (lag and acceleration planned for, no steady lag)."""
    t = np.arange(0.0, 12.0 + 1e-9, 0.05)
    trajectory = Trajectory('line', t, 0.3 * t, 0.0 * t)
    true, _, commands, reference, _ = _open_loop(PIONEER, trajectory, settle=0.0)
    steady = slice(50, 95)          # 5-9.5 s: before the horizon sees the stop at 12 s
    error = np.hypot(true[steady, 0] - reference[steady, 0], true[steady, 1] - reference[steady, 1])
    assert error.max() < 2e-3, error.max()
    np.testing.assert_allclose(commands[steady, 0], 0.3, atol=5e-3)


def test_the_first_command_stays_in_the_band_the_base_follows():
    """From rest, a reference far ahead: the first command is at most a_max T0 / (1 - e^(-T0/tau))
    (the robot file's gain times it, applied) above the base's velocity, where the lag model
    promises the most the base can gain in a period, a_max T0; the base then ramps for part of
    the period, and the nominal base with it (the simulator's own velocity loop)."""
    planner = PreviewPlanner(P2OS, 0.1, 2.0)
    planner.reset((0.0, 0.0, 0.0))
    far = 2.0 + 0.0 * np.arange(planner.steps)
    v, _ = planner.plan(far, 0.0 * far)
    band = P2OS.max_linear_acceleration * band_time(P2OS.velocity_time_constant, 0.1)
    assert P2OS.max_linear_acceleration * P2OS.velocity_time_constant < v <= band + 1e-12


@pytest.mark.parametrize('limits', [PIONEER, P2OS], ids=['pioneer2dx', 'pioneer3dx_p2os'])
def test_a_plan_at_the_band_s_edge_keeps_the_nominal_base_the_simulated_base(limits):
    """A reference far ahead and to the side: the plan commands at the band's edge for seconds,
    where the base ramps for part of every period (no lag model says so); its commands replayed
    in PioneerSimulator put the robot where the nominal base is, within 10 micrometres (the
    midpoint heading of eq. (1) per substep against the exact arc)."""
    planner = PreviewPlanner(limits, 0.1, 2.0)
    planner.reset((0.0, 0.0, 0.0))
    simulator = PioneerSimulator(limits)
    ramping = 0
    for _ in range(30):
        x, y, _ = planner.pose
        far = np.full(planner.steps, 3.0)
        v, w = planner.plan(x + far, y + 0.5 * far)
        ramping += abs(limits.linear_gain * v - planner.velocity[0]) > \
            limits.linear_gain * limits.max_linear_acceleration * limits.velocity_time_constant
        simulator.command(v, w, simulator.time)
        for _ in range(5):
            simulator.step(0.02)
        planner.advance()
        gap = math.hypot(simulator.pose[0] - planner.pose[0], simulator.pose[1] - planner.pose[1])
        assert gap < 1e-5, gap
        np.testing.assert_allclose(simulator.velocity, planner.velocity, atol=1e-9)
    assert ramping >= 3


@pytest.mark.parametrize('held', [False, True], ids=['positions', 'held-headings'])
@pytest.mark.parametrize('blocking', [{}, dict(fine=0.4, block=0.3)], ids=['free', 'blocked'])
def test_position_jacobian_matches_finite_differences(blocking, held):
    """d position / d unknowns, every command free or held over blocks (u = B z), with a
    fractional delay, gains and the cross-track weight; and with the headings held at the last
    samples (the path's end), d heading / d unknowns below the positions' rows."""
    limits = dataclasses.replace(PIONEER, command_delay=0.189, linear_gain=0.9, angular_gain=1.1)
    planner = PreviewPlanner(limits, 0.1, 1.0, cross_weight=1.5, **blocking)
    planner.reset((0.3, 0.2, 0.5), velocity=(0.2, 0.3), in_flight=[[0.25, 0.1], [0.3, 0.2]])
    n, m = planner.steps, planner.blocks
    assert m == (n if not blocking else 6)      # 4 free periods, then blocks of 3, 3
    rng = np.random.default_rng(1)
    z = np.concatenate([0.2 + 0.1 * rng.random(m), 0.5 * rng.standard_normal(m)])
    ref_x, ref_y = np.linspace(0.4, 1.0, n), np.linspace(0.3, 0.8, n)
    planner._reference = ref_x + 1j * ref_y
    planner._frame = np.exp(-1j * np.linspace(0.0, 1.0, n))
    planner._free_now = planner._free()
    if held:
        planner._held = np.arange(n) >= n - 3
        planner._hold = np.full(n, 0.7)

    def commands(flat):
        return np.stack([planner._blocking @ flat[:m], planner._blocking @ flat[m:]], axis=1)
    _, (position, jacobian, _, _) = planner._cost(commands(z), True)
    assert jacobian.shape == (2 * n + (3 if held else 0), 2 * m)
    for column in (0, 3, m + 1, 2 * m - 1):
        bumped = z.copy()
        bumped[column] += 1e-6
        _, (moved, _, _, _) = planner._cost(commands(bumped), True)
        np.testing.assert_allclose((moved - position) / 1e-6, jacobian[:, column], atol=1e-6)


def test_a_late_call_keeps_the_plan_on_the_reference_clock():
    """Two advances without a plan between them (a missed control period) move the nominal base
    two periods on with the planned commands."""
    planner = PreviewPlanner(PIONEER, 0.1, 2.0)
    planner.reset((0.0, 0.0, 0.0))
    x = 0.05 * np.arange(1, planner.steps + 1)
    planner.plan(x, 0.0 * x)
    planned = planner.poses[1].copy()
    planner.advance()
    planner.advance()
    np.testing.assert_allclose(planner.pose, planned, atol=1e-12)


def test_reversing_is_only_a_matter_of_the_speed_bounds():
    """With min_speed = -max_linear_velocity (not the tracker's setting: it plans forward only)
    a reference behind the robot is reached driving backwards, facing the same way."""
    planner = PreviewPlanner(PIONEER, 0.1, 2.0, min_speed=-PIONEER.max_linear_velocity)
    planner.reset((0.0, 0.0, 0.0))
    behind = -0.3 + 0.0 * np.arange(planner.steps)
    for _ in range(60):
        planner.plan(behind, 0.0 * behind)
        planner.advance()
    x, y, theta = planner.pose
    assert abs(x + 0.3) < 0.01 and abs(y) < 0.01 and abs(theta) < 0.05
    forward = PreviewPlanner(PIONEER, 0.1, 2.0)
    forward.reset((0.0, 0.0, 0.0))
    v, _ = forward.plan(behind, 0.0 * behind)
    assert v >= 0.0


def test_allow_reverse_switches_the_speed_bound_both_ways():
    """allow_reverse (a plan through a navigation path's cusp) is the min_speed bound switched at
    run time: the reference behind is reached backwards, and once switched back the plan is
    forward only again."""
    planner = PreviewPlanner(PIONEER, 0.1, 2.0)
    planner.reset((0.0, 0.0, 0.0))
    behind = -0.3 + 0.0 * np.arange(planner.steps)
    planner.allow_reverse(True)
    for _ in range(60):
        planner.plan(behind, 0.0 * behind)
        planner.advance()
    x, y, theta = planner.pose
    assert abs(x + 0.3) < 0.01 and abs(y) < 0.01 and abs(theta) < 0.05
    planner.allow_reverse(False)
    planner.reset((0.0, 0.0, 0.0))
    v, _ = planner.plan(behind, 0.0 * behind)
    assert v >= 0.0 and (planner.commands[:, 0] >= 0.0).all()


@pytest.mark.parametrize('limits', [PIONEER, P2OS], ids=['pioneer2dx', 'pioneer3dx_p2os'])
def test_a_braking_plan_stops_the_lagging_base_sooner_and_never_reverses_it(limits):
    """At 0.2 m/s, a stop 8 cm ahead: on zero commands the lagging base coasts on past it (to
    10.9 cm on the Pioneer 2DX, 21.3 cm on the 3-DX with its longer lag and delay). A braking plan
    commands V < 0 while the base still moves forward, so it stops within 1.5 cm of the stop, and
    the base's V stays at or above 0 (to 1 mm/s: the rows are a penalty) all the way."""
    def stop(braking):
        planner = PreviewPlanner(limits, 0.1, 2.0)
        planner.allow_reverse(False, braking=braking)
        planner.reset((0.0, 0.0, 0.0), (0.2, 0.0))
        ahead = np.full(planner.steps, 0.08)
        slowest, lowest = math.inf, math.inf
        for _ in range(50):
            planner.plan(ahead, 0.0 * ahead, ended=True)
            lowest = min(lowest, planner.commands[0, 0])
            planner.advance()
            slowest = min(slowest, planner.velocity[0])
        return planner.pose[0], slowest, lowest
    coasted, _, lowest = stop(False)
    assert coasted > 0.1 and lowest >= 0.0
    braked, slowest, lowest = stop(True)
    assert abs(braked - 0.08) < 0.015 and lowest < -0.05 and slowest > -1e-3


@pytest.mark.parametrize('limits', [PIONEER, P2OS], ids=['pioneer2dx', 'pioneer3dx_p2os'])
def test_the_plan_holds_the_heading_given_where_the_reference_has_ended(limits):
    """A robot 4 mm beside a reference that brakes to its end 10 cm ahead, heading 0.05 rad
    off it: on the positions alone the plan turns across to take the last millimetres and stops
    turned by 0.13-0.19 rad; with the end's heading held it never turns further off than it
    started and stops within 0.025 rad of it."""
    def settle(held):
        planner = PreviewPlanner(limits, 0.1, 2.0)
        planner.reset((0.0, 0.004, 0.05), (0.1, 0.0))
        ahead = np.minimum(0.1, 0.01 * np.arange(1, planner.steps + 1))
        largest = 0.0
        for _ in range(50):
            hold = np.where(ahead >= 0.1, 0.0, np.nan) if held else None
            planner.plan(ahead, 0.0 * ahead, ended=bool((ahead >= 0.1).all()), hold=hold)
            planner.advance()
            ahead = np.minimum(0.1, ahead + 0.01)
            largest = max(largest, abs(planner.pose[2]))
        return planner.pose[2], largest
    assert abs(settle(False)[0]) > 0.1
    heading, largest = settle(True)
    assert abs(heading) < 0.025 and largest <= 0.05 + 1e-3


def test_at_rest_at_the_path_s_end_the_plan_does_not_turn():
    """A plan at rest on a reference that has ended: W moves nothing, so only ``ended`` stops the
    command-change penalty holding a W it had (the nominal base turned on the spot for ever,
    seen after a plan through a cusp)."""
    def settle(ended):
        planner = PreviewPlanner(PIONEER, 0.1, 2.0)
        planner.reset((0.0, 0.0, 0.0), (0.0, 0.05), commands=np.tile((0.0, 0.05), (planner.steps, 1)))
        here = np.zeros(planner.steps)
        for _ in range(30):
            planner.plan(here, here, ended=ended)
            planner.advance()
        return planner
    assert abs(settle(False).commands[:, 1]).max() > 0.01       # the W it was given, held
    done = settle(True)
    assert abs(done.commands[:, 1]).max() == 0.0 and abs(done.velocity[1]) < 1e-3


def test_bad_input_is_refused_with_a_clear_error():
    with pytest.raises(PreviewError, match='at least one period'):
        PreviewPlanner(PIONEER, 0.1, 0.05)
    with pytest.raises(PreviewError, match='at least one period'):
        PreviewPlanner(PIONEER, 0.1, math.nan)
    planner = PreviewPlanner(PIONEER, 0.1, 1.0)
    with pytest.raises(PreviewError, match='needs 10 reference positions'):
        planner.plan(np.zeros(9), np.zeros(9))
    x = np.zeros(10)
    x[3] = math.nan
    with pytest.raises(PreviewError, match='not finite'):
        planner.plan(x, np.zeros(10))
    with pytest.raises(PreviewError, match='needs 10 held headings'):
        planner.plan(np.zeros(10), np.zeros(10), hold=np.zeros(3))


def test_the_tracker_with_the_preview_meets_the_abrupt_paths_targets():
    """The default tracker (feedforward: preview) on the abrupt path of Figs. 10-11, Pioneer 2DX:
    max cross-track within 30 mm, final error within 5 mm (issue 22's targets; the one-lag
    feed-forward gives 47 mm and 1.8 mm), and under half the one-lag feed-forward's RMS."""
    from robust_tracker.control.hinf import make_hinf_tracker
    from robust_tracker.evaluate.closed_loop import run_closed_loop, run_metrics
    trajectory = builtin_trajectory('abrupt')
    figures = {}
    for mode in ('preview', 'lag'):
        run = run_closed_loop(make_hinf_tracker(PIONEER, feedforward=mode), trajectory, PIONEER)
        figures[mode] = run_metrics(run, trajectory)
    preview = figures['preview']
    assert math.isfinite(preview['controller_goal_time_s'])
    assert preview['max_cross_track_error_m'] <= 0.030
    assert preview['final_position_error_m'] <= 0.005
    assert preview['rms_position_error_m'] < 0.5 * figures['lag']['rms_position_error_m']


def test_a_reference_taken_over_mid_way_is_planned_from_the_robot_then():
    """reset() knows the trajectory's origin, not the time now: a tracker reset with the
    reference 10 s under way plans from the robot's pose at its first step, not from a nominal
    base that ran blind since the origin."""
    from robust_tracker.control.hinf import make_hinf_tracker
    t = np.arange(0.0, 20.0 + 1e-9, 0.05)
    trajectory = Trajectory('line', t, 0.2 * t, 0.0 * t)
    tracker = make_hinf_tracker(PIONEER)
    pose = (2.0, 0.05, 0.0)                    # where the reference is at 10 s, 5 cm aside
    tracker.reset(trajectory, pose, 0.0)
    tracker.step(10.0, pose)
    assert np.allclose(tracker._planner.pose, pose)
    # one period later the nominal base has moved one period on, not 100
    tracker.step(10.1, pose)
    assert math.hypot(tracker._planner.pose[0] - 2.0, tracker._planner.pose[1] - 0.05) < 0.05


def test_the_cost_of_several_plans_at_once_is_each_plan_s_cost():
    """The batched cost (the plan compares its warm starts in one call) equals the cost of each
    command sequence alone, with the cross-track frame and commands in flight."""
    limits = dataclasses.replace(PIONEER, command_delay=0.189, linear_gain=0.9, angular_gain=1.1)
    planner = PreviewPlanner(limits, 0.1, 1.0, cross_weight=1.5, fine=0.4, block=0.3)
    planner.reset((0.3, 0.2, 0.5), velocity=(0.2, 0.3), in_flight=[[0.25, 0.1], [0.3, 0.2]])
    n = planner.steps
    planner._reference = np.linspace(0.4, 1.0, n) + 1j * np.linspace(0.3, 0.8, n)
    planner._frame = np.exp(-1j * np.linspace(0.0, 1.0, n))
    planner._free_now = planner._free()
    planner._held, planner._hold = np.arange(n) >= n - 2, np.full(n, 0.4)
    planner.allow_reverse(False, braking=True)
    rng = np.random.default_rng(2)
    plans = np.stack([np.column_stack([0.4 * rng.random(n), rng.standard_normal(n)])
                      for _ in range(3)])
    together, _ = planner._cost(plans, False)
    assert together.shape == (3,)
    alone = [planner._cost(plan, False)[0] for plan in plans]
    np.testing.assert_allclose(together, alone, rtol=1e-12)
    assert len(set(np.round(alone, 9))) == 3


def test_bounded_command_changes_plan_a_gentler_approach_and_lift_without_a_trace():
    """limit_changes: a reference 0.2 m to the side of a robot driving along x is approached
    with every planned command change within the bound (the first one exactly, the rest as a
    penalty, within a few per cent); lifted again, the plan is the unbounded planner's."""
    step = (0.03, 0.175)

    def planner_at_speed():
        planner = PreviewPlanner(PIONEER, 0.1, 4.0, fine=1.0, block=0.3, cross_weight=1.5)
        planner.reset((0.0, 0.0, 0.0), velocity=(0.2, 0.0))
        return planner
    n = planner_at_speed().steps
    x = 0.2 * 0.1 * np.arange(1, n + 1)
    side = np.full(n, 0.2)
    free, bounded = planner_at_speed(), planner_at_speed()
    bounded.limit_changes(step)
    free.plan(x, side, np.zeros(n))
    bounded.plan(x, side, np.zeros(n))
    changes = np.abs(np.diff(np.vstack([[0.2, 0.0], bounded.commands]), axis=0))
    assert np.all(changes[0] <= np.array(step) + 1e-12)
    assert np.all(changes <= 1.05 * np.array(step)), changes.max(axis=0)
    unbounded = np.abs(np.diff(np.vstack([[0.2, 0.0], free.commands]), axis=0))
    assert unbounded[:, 1].max() > 1.5 * step[1]          # the bound did something
    bounded.limit_changes(None)
    again = planner_at_speed()
    bounded.reset((0.0, 0.0, 0.0), velocity=(0.2, 0.0))
    bounded.plan(x, side, np.zeros(n))
    again.plan(x, side, np.zeros(n))
    np.testing.assert_array_equal(bounded.commands, again.commands)


@pytest.mark.parametrize('name', ['circle', 'abrupt', 'stops'])
def test_the_goal_is_declared_where_the_lagging_base_comes_to_rest(name):
    """The identified Pioneer 3-DX (0.654 s lag + 0.189 s delay) coasts on by its velocity times
    (lag + delay) once the commands go to zero: the goal is declared only when both the robot
    and the point where it comes to rest are within goal_tolerance, so it rests within it (it
    rested 10.9 mm from the circle's end, 10.0 mm from the abrupt path's, 9.4 mm from the stops'
    while the goal was judged at the robot alone)."""
    from robust_tracker.control.hinf import make_hinf_tracker
    from robust_tracker.evaluate.closed_loop import run_closed_loop, run_metrics
    trajectory = builtin_trajectory(name)
    tracker = make_hinf_tracker(P2OS)
    run = run_closed_loop(tracker, trajectory, P2OS)
    metrics = run_metrics(run, trajectory)
    assert math.isfinite(run.goal_time)
    assert metrics['final_position_error_m'] < tracker.settings.goal_tolerance
