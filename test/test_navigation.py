"""The navigation core without ROS: frames, cusps, the reversing tracker, the goal heading, the
map->odom correction, the safety stop and the simulator's obstacles (docs/navigation.md)."""
import math
from types import SimpleNamespace

import numpy as np
import pytest
import yaml

from robust_tracker.config import config_path
from robust_tracker.control.hinf import make_hinf_tracker
from robust_tracker.control.interface import TrackingInputError
from robust_tracker.control.localization import (MapOdomCorrection,
                                                 load_localization_settings)
from robust_tracker.control.navigation import NavigationTracker, load_navigation_settings
from robust_tracker.control import safety
from robust_tracker.design.model import linearize
from robust_tracker.evaluate.closed_loop import run_closed_loop, run_metrics, evaluate
from robust_tracker.evaluate.navigation import run_navigation
from robust_tracker.reference.cusps import segment_directions, split_at_cusps
from robust_tracker.reference.frames import (PoseHistory, compose, interpolate_pose, inverse,
                                             relative_pose)
from robust_tracker.reference.trajectories import Trajectory, builtin_trajectory
from robust_tracker.sim.laser import load_laser_config
from robust_tracker.sim.multi_robot import MultiRobotWorld, RobotSpec
from robust_tracker.sim.obstacles import box_gap, boxes_overlap, obstacle_rows
from robust_tracker.sim.robot import load_robot_limits
from robust_tracker.sim.simulator import PioneerSimulator, SimulatorError

LIMITS = load_robot_limits()


def navigation_tracker(tolerance=0.0):
    return NavigationTracker(make_hinf_tracker(LIMITS), load_navigation_settings(), tolerance)


def straight(length=2.0, speed=0.2, heading=0.0, direction=1.0, timed=True):
    """A straight path from the origin along ``heading`` (direction -1: driven backwards, pose
    headings ``heading`` while travelling the opposite way)."""
    s = np.arange(0.0, length + 1e-9, 0.05)
    travel = heading + (0.0 if direction > 0 else math.pi)
    x, y = s * math.cos(travel), s * math.sin(travel)
    theta = np.full(s.size, heading)
    if timed:
        return Trajectory('straight', s / speed, x, y, theta)
    return Trajectory.from_path('straight', x, y, theta)


# ---------------------------------------------------------------------------------------------
# frames
# ---------------------------------------------------------------------------------------------
def test_compose_inverse_and_relative_pose():
    transform, pose = (1.0, -2.0, 2.5), (0.3, 0.4, -1.0)
    assert compose(inverse(transform), compose(transform, pose)) == pytest.approx(pose, abs=1e-12)
    assert relative_pose(transform, compose(transform, pose)) == pytest.approx(pose, abs=1e-12)
    assert interpolate_pose((0, 0, 3.0), (1, 2, -3.0), 0.5) == pytest.approx(
        (0.5, 1.0, math.pi), abs=1e-9)   # the shorter turn, through pi


def test_pose_history_interpolates_and_refuses():
    history = PoseHistory(1.0)
    assert history.add(0.0, (0.0, 0.0, 0.0)) and history.add(0.1, (0.1, 0.0, 0.2))
    assert not history.add(0.1, (5.0, 5.0, 0.0))          # not newer: refused
    assert not history.add(0.2, (math.nan, 0.0, 0.0))     # not finite: refused
    assert history.at(0.05) == pytest.approx((0.05, 0.0, 0.1))
    assert history.at(-0.01) is None and history.at(0.11) is None
    for k in range(2, 30):
        history.add(0.1 * k, (0.1 * k, 0.0, 0.0))
    assert history.oldest >= history.newest - 1.0 - 1e-9   # the span is kept


# ---------------------------------------------------------------------------------------------
# cusps and the backwards law
# ---------------------------------------------------------------------------------------------
def test_parking_splits_into_forward_backward_forward_stretches():
    parking = builtin_trajectory('parking')
    pieces = split_at_cusps(parking)
    assert [piece.reverse for piece in pieces] == [False, True, False]
    assert [piece.first for piece in pieces[1:]] == [piece.last for piece in pieces[:-1]]
    for piece in pieces:
        # in its frame of travel every stretch is driven forwards
        assert np.all(piece.trajectory.travel_directions > 0)
        assert piece.arc_offset == pytest.approx(parking.arc_lengths[piece.first])
    backwards = pieces[1].trajectory
    assert backwards.headings[5] == pytest.approx(
        math.remainder(parking.headings[pieces[1].first + 5] + math.pi, 2 * math.pi))
    forward = builtin_trajectory('abrupt')
    assert split_at_cusps(forward)[0].trajectory is forward


def test_standing_still_keeps_the_direction_of_travel():
    # a timed path that stops and turns its heading on the spot by more than 90 deg, then goes on
    t = np.array([0.0, 1.0, 2.0, 3.0, 4.0])
    x = np.array([0.0, 0.2, 0.2, 0.2, 0.4])
    theta = np.array([0.0, 0.0, 1.0, 2.0, 2.0])
    path = Trajectory('turn', t, x, np.zeros(5), theta)
    assert list(segment_directions(path)) == [1.0, 1.0, 1.0, -1.0]
    assert [p.reverse for p in split_at_cusps(path)] == [False, True]


def test_reverse_linearisation_mirrors_the_forward_one():
    """Eq. (3) at (V0 < 0, theta0) is eq. (3) at (-V0, theta0 + pi) with the input (V, W) ->
    (-V, W): the mirrored frame of control.navigation (docs/navigation.md)."""
    for speed, heading in ((-0.5, math.radians(45.0)), (-0.1, 1.0), (-0.9, -2.5)):
        a_back, b_back = linearize(speed, heading)
        a_fwd, b_fwd = linearize(-speed, heading + math.pi)
        assert np.allclose(a_back, a_fwd)
        assert np.allclose(b_back, b_fwd @ np.diag([-1.0, 1.0]))


@pytest.mark.parametrize('timed', [True, False])
def test_backwards_path_is_the_forward_law_in_the_mirrored_frame(timed):
    """Driving a path backwards commands exactly (-V, W) of the forward law on the mirrored
    problem (headings + pi), sample by sample."""
    backwards = straight(direction=-1.0, timed=timed)
    mirrored = Trajectory('m', backwards.t, backwards.x, backwards.y, backwards.headings + math.pi,
                          timed=timed)
    navigation = navigation_tracker()
    forward = make_hinf_tracker(LIMITS)
    start = (0.05, 0.03, 0.1)
    run = run_closed_loop(navigation, backwards, LIMITS, start_pose=start)
    reference = run_closed_loop(forward, mirrored, LIMITS, start_pose=(0.05, 0.03, 0.1 + math.pi))
    n = min(len(run.commands), len(reference.commands))
    assert np.allclose(run.commands[:n, 0], -reference.commands[:n, 0], atol=1e-9)
    assert np.allclose(run.commands[:n, 1], reference.commands[:n, 1], atol=1e-9)
    assert run.commands[20:60, 0].max() < 0.0             # backwards indeed
    assert navigation.goal_reached


def test_forward_paths_are_tracked_exactly_as_by_the_hinf_tracker():
    trajectory = builtin_trajectory('circle')
    _, alone = evaluate('hinf', trajectory, LIMITS)
    wrapped = run_metrics(run_closed_loop(navigation_tracker(), trajectory, LIMITS), trajectory)
    for key in ('rms_position_error_m', 'max_cross_track_error_m', 'controller_goal_time_s'):
        assert wrapped[key] == alone[key], key


@pytest.mark.parametrize('timed', [True, False])
def test_parking_with_cusps_stays_on_the_path_and_turns_to_the_goal_heading(timed):
    parking = builtin_trajectory('parking')
    path = parking if timed else Trajectory.from_path('p', parking.x, parking.y, parking.theta)
    run = run_navigation(path, LIMITS, path.initial_pose(), goal_heading_tolerance=0.02)
    distance = path.project(run.poses[:, 0], run.poses[:, 1])[1]
    assert distance.max() < 0.03
    x, y, heading = path.final_pose()
    assert math.isfinite(run.goal_time)
    assert math.hypot(run.poses[-1, 0] - x, run.poses[-1, 1] - y) < 0.01
    assert abs(math.remainder(run.poses[-1, 2] - heading, 2 * math.pi)) <= 0.021


def test_the_timed_parking_is_planned_through_its_cusps_within_1_3x_the_physical_limit():
    """The preview plans each stretch on through the cusp ahead (the next stretch driven with
    V < 0 in this one's frame), as the physical limit does: the robot starts reversing before the
    timed reference does, instead of stopping at the cusp and starting from rest behind it.
    Before: RMS 42.7 mm; measured 19.0 mm, 1.22x the limit (bench/bench_navigation.py)."""
    from robust_tracker.evaluate.limit import physical_limit, window_rms
    parking = builtin_trajectory('parking')
    run = run_navigation(parking, LIMITS, parking.initial_pose(), goal_heading_tolerance=0.02)
    speed = run.commands[:, 0]
    for piece in split_at_cusps(parking)[:-1]:
        cusp = float(piece.trajectory.t[-1] - parking.t[0])
        before = (run.times > cusp - 1.0) & (run.times <= cusp)
        after = -1.0 if not piece.reverse else 1.0       # the sign of the next stretch's travel
        assert (np.sign(speed[before]) == after).any(), (cusp, speed[before])
    record = run.as_closed_loop()
    limit = physical_limit(parking, LIMITS, [run.commands]).rms_position_error_m
    assert window_rms(record, parking) <= 1.3 * limit


def test_the_untimed_parking_reference_ramps_at_the_cusps_and_is_scored_on_its_timing():
    """An untimed parking path: its reference (with the preview: the path's own timing) brakes
    into each cusp and speeds up from the base's velocity after it at what the base can do, so
    the robot keeps up: within 5 mm of the path (22.7 mm when the virtual-time reference ran at
    path_speed from the cusp with the 'lag' feed-forward; 11.8 mm with that reference ramped)
    and, against the timing its reference drew (retimed_reference, the physical limit's
    reference for an untimed path), an RMS of 5 mm or less (47.0 and 15.0 mm; 6.4 mm with a
    plan that neither braked nor held the end's heading, measured 3.5 mm)."""
    from robust_tracker.evaluate.limit import window_rms
    from robust_tracker.evaluate.navigation import retimed_reference
    parking = builtin_trajectory('parking')
    path = Trajectory.from_path('p', parking.x, parking.y, parking.theta)
    run = run_navigation(path, LIMITS, path.initial_pose(), goal_heading_tolerance=0.02)
    assert path.project(run.poses[:, 0], run.poses[:, 1])[1].max() < 0.005
    retimed = retimed_reference(run)
    assert retimed.timed and retimed.t[-1] == pytest.approx(run.goal_time)
    assert path.project(retimed.x, retimed.y)[1].max() < 1e-6          # on the path
    assert retimed.x[-1] == pytest.approx(path.x[-1]) and retimed.y[-1] == pytest.approx(path.y[-1])
    record = run.as_closed_loop()
    assert window_rms(record, retimed) <= 0.005


@pytest.mark.parametrize('robot', ['pioneer2dx.yaml', 'pioneer3dx_p2os.yaml'])
def test_the_untimed_parking_rests_on_its_end_facing_the_path(robot):
    """The untimed parking's last stretch is 0.2 m. Its plan brakes (V < 0 while the base
    still moves forward: the lagging base coasted 5.6 mm past the end on zero commands, 2DX) and
    holds the path's heading once its timing has ended (on the positions alone the plan turned
    the robot 0.21 rad (2DX) and 0.47 rad (3-DX) off it to take the last millimetres). So the robot
    stops within goal_tolerance of the end, at most 0.07 rad off the heading of the path where it
    is within 0.3 m of the end, and the goal comes within 17 s (19.8 and 24.8 s without either)."""
    limits = load_robot_limits(config_path(robot))
    parking = builtin_trajectory('parking')
    path = Trajectory.from_path('p', parking.x, parking.y, parking.theta)
    run = run_navigation(path, limits, path.initial_pose(), goal_heading_tolerance=0.02)
    x, y, heading = path.final_pose()
    tolerance = make_hinf_tracker(limits).settings.goal_tolerance
    assert math.hypot(run.poses[-1, 0] - x, run.poses[-1, 1] - y) < tolerance
    near = np.hypot(run.poses[:, 0] - x, run.poses[:, 1] - y) < 0.3
    segment = path.project(run.poses[:, 0], run.poses[:, 1])[2]
    off = np.abs(np.remainder(run.poses[:, 2] - path.headings[segment] + math.pi, 2 * math.pi)
                 - math.pi)[near]
    assert off.max() <= 0.07, off.max()
    assert run.goal_time <= 17.0


def test_a_path_taken_over_in_the_other_direction_plans_on_its_own_clock():
    """A path that replaces the one in force (keep_state) and starts in the other direction is
    not a cusp: the plan of the old path, 10 s into its clock, is not handed over mirrored; the
    new path's plan runs on its own clock from 0."""
    tracker = navigation_tracker()
    tracker.reset(straight(length=3.0), (0.0, 0.0, 0.0), 0.0)
    for k in range(100):
        tracker.step(0.1 * k, (0.02 * k, 0.0, 0.0))
    assert tracker.tracker._plan_time > 9.0
    backwards = straight(length=1.0, direction=-1.0)
    here = (2.0, 0.0, 0.0)
    moved = Trajectory('back', backwards.t, backwards.x + here[0], backwards.y, backwards.theta)
    tracker.reset(moved, here, 10.0, keep_state=True)
    tracker.step(10.0, here)
    assert tracker.tracker._plan_time == pytest.approx(0.0, abs=1e-9)
    assert tracker.tracker._planner.pose[:2] == pytest.approx(here[:2], abs=1e-6)


def test_an_approach_after_a_relocalisation_goes_on_through_a_cusp():
    """The plan moved by a relocalisation just before a cusp keeps its bounded command changes
    on the next stretch, where it goes on mirrored (not a plan from rest at the robot)."""
    parking = builtin_trajectory('parking')
    tracker = navigation_tracker()
    pose = parking.initial_pose()
    tracker.reset(parking, pose, 0.0)
    cusp = float(split_at_cusps(parking)[0].trajectory.t[-1] - parking.t[0])
    time = 0.0
    while time < cusp - 0.5:
        x, y, theta, _, _ = parking.sample(parking.t[0] + time)
        tracker.step(time, (x, y, theta))
        time += 0.1
    tracker.move_frame((0.05, 0.0, 0.0))
    while time < cusp + 0.3:
        x, y, theta, _, _ = parking.sample(parking.t[0] + time)
        tracker.step(time, (x, y, theta))
        time += 0.1
    assert tracker.stretches[0] == 2 and tracker.reversing
    assert tracker.tracker._planner.change_step is not None and tracker.tracker._approach > 0


def test_goal_heading_turn_on_the_spot_within_the_limits():
    # a line whose last pose turns the heading by 1.5 rad: without a goal heading the robot ends
    # well off it (the reference, braking into the end, turns it by part of it); with one it
    # turns on the spot to it, then declares the goal
    s = np.arange(0.0, 1.0 + 1e-9, 0.05)
    theta = np.zeros(s.size)
    theta[-1] = 1.5
    path = Trajectory.from_path('line', s, np.zeros(s.size), theta)
    plain = run_navigation(path, LIMITS, (0.0, 0.0, 0.0))
    assert abs(plain.poses[-1, 2] - 1.5) > 0.1
    run = run_navigation(path, LIMITS, (0.0, 0.0, 0.0), goal_heading_tolerance=0.02)
    assert abs(run.poses[-1, 2] - 1.5) <= 0.021
    assert run.goal_time > plain.goal_time + 1.0    # declared only once turned
    # the same run until the position goal, then a turn on the spot (V = 0)
    turning = (run.times > plain.goal_time + 0.05) & (run.times <= run.goal_time)
    assert turning.sum() > 10 and np.all(run.commands[turning, 0] == 0.0)
    assert np.abs(run.commands[turning, 1]).max() > 0.1
    # every command within reach of the base (its band around its velocity), the turn's too
    from test_tracker_node import commands_within_reach_of_the_base
    assert commands_within_reach_of_the_base(
        [(t, v, w) for t, (v, w) in zip(run.times, run.commands)], -1.0, 0.1)


def test_speed_scale_holds_the_timed_reference_and_nothing_is_caught_up():
    path = straight(length=3.0)
    tracker = navigation_tracker()
    tracker.reset(path, (0.0, 0.0, 0.0), 0.0)
    for k in range(30):
        tracker.step(0.1 * k, (0.02 * k, 0.0, 0.0))
    held = tracker.reference_pose(3.0)
    for k in range(30, 60):      # stopped for 3 s: the reference waits
        v, w = tracker.step(0.1 * k, (0.6, 0.0, 0.0), 0.0)
    # the clock ran at the last sample's scale until this one: held since 3.0 s
    assert tracker.path_time(5.9) == pytest.approx(3.0, abs=1e-9)
    assert tracker.reference_pose(5.9) == pytest.approx(held, abs=1e-9)
    assert v == 0.0 and w == 0.0
    with pytest.raises(TrackingInputError):
        tracker.step(6.1, (0.6, 0.0, 0.0), 1.5)


# ---------------------------------------------------------------------------------------------
# map -> odom correction
# ---------------------------------------------------------------------------------------------
def correction_with_odometry(settings=None, until=2.5):
    """A correction fed odometry every 0.05 s up to ``until`` [s], the robot at 1 m/s along x."""
    correction = MapOdomCorrection(settings or load_localization_settings())
    for k in range(int(round(until / 0.05)) + 1):
        correction.add_odometry(0.05 * k, (0.05 * k, 0.0, 0.0))
    return correction


def test_a_map_frame_path_given_after_the_localiser_started_does_not_steer_on_one_fix():
    """run_navigation's lead_time: the localiser runs 1 s before the path is given, the robot
    standing, and the run starts with the path. Given with the localiser's first fix, the robot
    steers on that fix's noise (2 cm, 0.01 rad) until more are averaged: up to 0.59 rad/s in the
    first second on a straight line (seed 3). Given a second later, on the mean of ten fixes, at
    most a tenth of that in every seed."""
    offset, noise = (1.0, 0.0, 0.3), (0.02, 0.02, 0.01)
    path = straight(length=1.0)
    start = compose(inverse(offset), path.initial_pose())
    first_fix, later = [], []
    for seed in range(4):
        for lead, turns in ((0.0, first_fix), (1.0, later)):
            run = run_navigation(path, LIMITS, start, offset=offset, noise=noise, seed=seed, lead_time=lead)
            assert run.times[0] == pytest.approx(float(path.t[0]))
            assert np.allclose(run.poses[0], start)                 # it stood until the path came
            turns.append(np.abs(run.commands[run.times <= run.times[0] + 1.0, 1]).max())
    assert max(first_fix) > 0.3 and max(later) < 0.1 * max(first_fix), (first_fix, later)


def test_correction_is_the_localisation_against_the_odometry_at_its_stamp():
    offset = (1.0, 0.0, 0.3)
    correction = correction_with_odometry()
    robot = (1.025, 0.0, 0.0)                       # odometry interpolated between two samples
    assert correction.add_localization(1.025, compose(offset, robot), 1.1) is None
    assert correction.applied == pytest.approx(offset, abs=1e-9)
    assert correction.to_map(robot) == pytest.approx(compose(offset, robot), abs=1e-9)


def test_correction_refuses_bad_localisations_with_the_reason():
    correction = correction_with_odometry()
    assert correction.add_localization(2.0, (3.0, 1.0, 0.0), 2.0) is None
    assert 'not finite' in correction.add_localization(2.1, (math.nan, 1.0, 0.0), 2.1)
    assert 'out of order' in correction.add_localization(1.9, (3.0, 1.0, 0.0), 2.1)
    assert 'stale' in correction.add_localization(2.2, (3.0, 1.0, 0.0), 4.0)
    assert correction.refused == 3 and correction.applied == pytest.approx((1.0, 1.0, 0.0))
    late = correction_with_odometry(until=10.0)     # 3 s of odometry kept: from 7.0 s on
    assert 'no odometry' in late.add_localization(6.5, (0.0, 0.0, 0.0), 7.0)
    assert late.refused == 1 and not late.available


def test_localisation_before_the_first_odometry_is_skipped_without_a_reason():
    """Start-up order: a localiser's fix that reaches the tracker before any odometry, or
    stamped before the first odometry, is no fault of the localiser's; it is skipped, not
    refused (tracker_node warns on a refusal), and the next fix is used."""
    correction = MapOdomCorrection(load_localization_settings())
    assert correction.add_localization(9.4, (1.0, 0.0, 0.0), 9.4) is None
    correction.add_odometry(10.0, (0.0, 0.0, 0.0))
    assert correction.add_localization(9.95, (1.0, 0.0, 0.0), 10.0) is None
    assert (correction.skipped, correction.refused, correction.available) == (2, 0, False)
    correction.add_odometry(10.05, (0.05, 0.0, 0.0))
    assert correction.add_localization(10.05, (1.05, 0.0, 0.0), 10.1) is None
    assert correction.available and correction.applied == pytest.approx((1.0, 0.0, 0.0))


def test_localisation_ahead_of_the_odometry_waits_for_it():
    correction = correction_with_odometry(until=1.0)
    assert correction.add_localization(1.2, (3.2, 0.0, 0.0), 1.2) is None
    assert not correction.available
    correction.add_odometry(1.25, (1.25, 0.0, 0.0))
    assert correction.available and correction.applied == pytest.approx((2.0, 0.0, 0.0))


def standing_correction(settings, at=(0.0, 0.0, 0.0)):
    """A correction whose robot stands at odometry pose ``at`` (odometry at 0 and 100 s)."""
    correction = MapOdomCorrection(settings)
    correction.add_odometry(0.0, at)
    correction.add_odometry(2.9, at)
    return correction


def test_jump_is_taken_after_confirmation_and_absorbed_at_a_bounded_rate():
    settings = load_localization_settings()
    correction = standing_correction(settings)
    correction.add_localization(0.5, (0.0, 0.0, 0.0), 0.5)
    # one outlier 0.5 m off moves nothing
    correction.add_localization(0.6, (0.0, 0.5, 0.0), 0.6)
    correction.add_localization(0.7, (0.0, 0.0, 0.0), 0.7)
    assert correction.target == pytest.approx((0.0, 0.0, 0.0), abs=1e-9)
    # a relocalisation of 0.2 m, confirmed: the target jumps, the applied moves smoothly
    for k in range(settings.jump_confirm):
        t = 0.8 + 0.1 * k
        correction.add_localization(t, (0.0, 0.2, 0.0), t)
    assert correction.target == pytest.approx((0.0, 0.2, 0.0), abs=1e-9)
    assert correction.jumps == 1
    steps = []
    for k in range(60):
        before = correction.applied[1]
        correction.advance(0.05, (0.0, 0.0, 0.0))
        steps.append(correction.applied[1] - before)
    assert correction.applied[1] == pytest.approx(0.2, abs=1e-9)
    steps = np.array(steps)
    assert steps.max() <= settings.max_linear_rate * 0.05 + 1e-12
    # the rate ramps up and down: its change per step within max_rate x dt / ramp_time (the
    # last sample, landing on the target, up to a quarter more)
    assert np.abs(np.diff(steps)).max() <= 1.25 * settings.max_linear_rate * 0.05 * 0.05 / \
        settings.ramp_time


def test_a_relocalisation_is_taken_at_once_only_while_the_tracker_plans():
    """NavigationInputs.advance: for a tracker whose preview plans (its plan moves with the
    correction), a confirmed relocalisation is applied whole on the next sample; for one that
    does not (an untimed path, feedforward lag), at the bounded rate as before. The filtered
    localisations before it move the same either way."""
    from robust_tracker.control.navigation import NavigationInputs
    from robust_tracker.control.safety import load_safety_settings
    settings = load_localization_settings()
    applied = {}
    for plans in (True, False):
        inputs = NavigationInputs(settings, load_safety_settings(), localizing=True)
        tracker = SimpleNamespace(plans=plans)
        rows = []
        for k in range(30):
            t = 0.1 * k
            inputs.add_odometry(t, (0.0, 0.0, 0.0))
            seen = (0.0, 0.2, 0.0) if k >= 10 else (0.001 * (k % 3), 0.0, 0.0)
            inputs.correction.add_localization(t, seen, t)
            rows.append(inputs.advance(0.1, (0.0, 0.0, 0.0), tracker))
        applied[plans] = np.array(rows)
    confirmed = 10 + settings.jump_confirm - 1
    assert applied[True][:confirmed] == pytest.approx(applied[False][:confirmed], abs=1e-12)
    assert applied[True][confirmed, 1] == pytest.approx(0.2, abs=2e-3)
    steps = np.diff(applied[False][:, 1])
    assert steps.max() <= settings.max_linear_rate * 0.1 + 1e-12
    assert applied[False][confirmed, 1] < 0.05
    assert applied[False][-1, 1] == pytest.approx(applied[True][-1, 1], abs=1e-9)


def test_heading_correction_far_from_the_odom_origin_moves_the_robot_by_its_angle():
    """Judged at the robot: a 0.15 rad heading correction 10 m from the odom origin is a turn of
    the robot's map pose, absorbed at the angular rate, not a 1.5 m translation."""
    settings = load_localization_settings()
    robot = (10.0, 0.0, 0.0)
    correction = standing_correction(settings, robot)
    correction.add_localization(0.5, robot, 0.5)
    for k in range(settings.jump_confirm):
        correction.add_localization(0.6 + k * 0.1, (10.0, 0.0, 0.15), 0.6 + k * 0.1)
    for _ in range(int((0.15 / settings.max_angular_rate + 2 * settings.ramp_time) / 0.05) + 2):
        x, y, _ = correction.to_map(robot)
        assert math.hypot(x - 10.0, y) < 1e-9          # the robot's map position stays
        correction.advance(0.05, robot)
    assert correction.to_map(robot)[2] == pytest.approx(0.15, abs=1e-9)


def test_localisation_noise_is_filtered():
    rng = np.random.default_rng(0)
    correction = MapOdomCorrection(load_localization_settings())
    errors = []
    for k in range(300):
        t = 0.1 * k
        correction.add_odometry(t, (0.1 * t, 0.0, 0.0))
        measured = (0.1 * t + rng.normal(0, 0.02), rng.normal(0, 0.02), rng.normal(0, 0.01))
        correction.add_localization(t, measured, t)
        correction.advance(0.1, (0.1 * t, 0.0, 0.0))
        errors.append(correction.to_map((0.1 * t, 0.0, 0.0))[1])
    assert np.std(errors[50:]) < 0.006          # of 0.02 m raw
    assert correction.jumps == 0


# ---------------------------------------------------------------------------------------------
# safety stop
# ---------------------------------------------------------------------------------------------
SAFETY = safety.load_safety_settings()


def test_scan_points_keep_returns_and_too_near_readings():
    points = safety.scan_points([1.0, math.inf, -math.inf, math.nan, 9.0], 0.0, math.pi / 2,
                                0.1, 8.0)
    assert points == pytest.approx(np.array([[1.0, 0.0], [-0.1, 0.0]]), abs=1e-12)


def test_free_distance_along_a_straight_plan():
    poses = np.column_stack((np.arange(0.0, 2.0, 0.02), np.zeros(100), np.zeros(100)))
    progress = poses[:, 0]
    front = 0.5 * SAFETY.footprint_length + SAFETY.padding
    distance = safety.free_distance(poses, progress, [[1.0, 0.1]], SAFETY)
    assert 1.0 - front - 0.02 <= distance <= 1.0 - front + 1e-9
    assert safety.free_distance(poses, progress, [[1.0, 0.5]], SAFETY) == math.inf   # beside
    assert safety.free_distance(poses, progress, [[0.1, 0.0]], SAFETY) == 0.0        # inside


def test_stopping_distance_and_stoppable_speed_are_inverse():
    for speed in (0.01, 0.1, 0.138, 0.3, 0.9):
        assert safety.stoppable_speed(safety.stopping_distance(speed, LIMITS), LIMITS) == \
            pytest.approx(speed)


def test_speed_scale_never_exceeds_one_and_stops_within_stop_distance():
    scales = [safety.speed_scale(d, 0.2, 2.0, 0.2, LIMITS, SAFETY)[0]
              for d in np.linspace(0.0, 2.0, 81)]
    assert max(scales) == 1.0 and all(0.0 <= s <= 1.0 for s in scales)
    assert np.all(np.diff(scales) >= 0.0)                       # closer: never faster
    assert safety.speed_scale(0.2, 0.2, 2.0, 0.2, LIMITS, SAFETY) == (0.0, pytest.approx(
        safety.speed_scale(0.2, 0.2, 2.0, 0.2, LIMITS, SAFETY)[1]))
    assert 'stopped' in safety.speed_scale(0.1, 0.2, 2.0, 0.2, LIMITS, SAFETY)[1]
    assert safety.speed_scale(math.inf, 0.2, 2.0, 0.2, LIMITS, SAFETY) == (1.0, None)
    assert 'stale' in safety.stale_scan(0.0, 1.0, SAFETY) and safety.stale_scan(
        0.8, 1.0, SAFETY) is None and 'none' in safety.stale_scan(None, 1.0, SAFETY)


# ---------------------------------------------------------------------------------------------
# simulator obstacles
# ---------------------------------------------------------------------------------------------
def test_obstacle_rows_validate():
    assert obstacle_rows([1.0, 2.0, 0.3, 0.5]).tolist() == [[1.0, 2.0, 0.0, 0.3, 0.5]]
    assert obstacle_rows([]).shape == (0, 5)
    for bad in ([1.0, 2.0, 0.3], [1.0, 2.0, 0.3, 0.0], [1.0, math.nan, 0.3, 0.3], ['a', 1, 1, 1]):
        with pytest.raises(SimulatorError):
            obstacle_rows(bad)


def test_box_gap_and_overlap():
    robot = (0.0, 0.0, 0.0, 0.44, 0.38)
    assert box_gap(robot, (1.0, 0.0, 0.0, 0.3, 0.3)) == pytest.approx(1.0 - 0.22 - 0.15)
    assert box_gap(robot, (0.3, 0.2, 0.0, 0.2, 0.2)) == 0.0
    assert box_gap(robot, (0.3, 0.3, 0.0, 0.2, 0.2)) == pytest.approx(0.01)
    rotated = (0.0, 0.0, math.pi / 4, 0.44, 0.38)
    assert boxes_overlap(rotated, obstacle_rows([0.3, 0.0, 0.1, 0.1])).tolist() == [True]
    assert boxes_overlap(rotated, obstacle_rows([0.0, 0.5, 0.1, 0.1])).tolist() == [False]


def test_world_robot_is_stopped_by_a_box_and_its_laser_sees_it():
    laser = load_laser_config()
    world = MultiRobotWorld([RobotSpec('', (0.0, 0.0, 0.0))], LIMITS, laser,
                            obstacles=obstacle_rows([1.5, 0.0, 0.3, 0.3]))
    ranges = world.scan()[0]
    assert ranges[laser.n_beams // 2] == pytest.approx(1.5 - 0.15 - laser.mount_x, abs=1e-9)
    for _ in range(600):
        world.command(0, 0.4, 0.0)
        world.step(0.01)
    x = world.state(0)[0]
    assert world.collisions[0] > 0 and 1.5 - 0.15 - 0.22 - 0.01 < x <= 1.5 - 0.15 - 0.22
    world.set_obstacles(None)
    for _ in range(50):
        world.command(0, 0.4, 0.0)
        world.step(0.01)
    assert world.state(0)[0] > x + 0.01          # removed: it drives on


def test_navigation_file_values_are_checked(tmp_path):
    with open(config_path('navigation.yaml')) as handle:
        data = yaml.safe_load(handle)
    data['localization']['filter_time'] = -1.0
    bad = tmp_path / 'navigation.yaml'
    bad.write_text(yaml.safe_dump(data))
    from robust_tracker.config import ConfigError
    with pytest.raises(ConfigError, match='filter_time'):
        load_localization_settings(str(bad))


class _PlanMoves:
    """A tracker stand-in that records the frame motions NavigationInputs hands it."""

    def __init__(self):
        self.motions = []

    def move_frame(self, motion):
        self.motions.append(motion)


def test_a_relocalisation_moves_the_plan_and_the_localisation_noise_does_not():
    """NavigationInputs.control_pose moves the law's plan with the correction while it absorbs a
    relocalisation (the plan is the robot's in the odometry frame), by exactly the change of the
    map pose it returns; the low-passed noise of every other localisation is left to the law."""
    from robust_tracker.control.navigation import NavigationInputs
    from robust_tracker.control.safety import load_safety_settings
    settings = load_localization_settings()
    inputs = NavigationInputs(settings, load_safety_settings(), localizing=True)
    plan = _PlanMoves()
    robot = (1.0, 0.5, 0.2)
    rng = np.random.default_rng(3)
    maps = []
    for k in range(40):
        t = 0.1 * k
        inputs.add_odometry(t, robot)
        noisy = (robot[0] + 0.02 * rng.standard_normal(), robot[1] + 0.02 * rng.standard_normal(),
                 robot[2] + 0.01 * rng.standard_normal())
        jump = k >= 20
        seen = compose((0.0, 0.2, 0.0), noisy) if jump else noisy
        inputs.correction.add_localization(t, seen, t)
        inputs.correction.advance(0.1, robot)
        before = len(plan.motions)
        maps.append(inputs.control_pose(robot, True, plan))
        if k < 20:
            assert len(plan.motions) == before, k          # noise: the law's
        elif len(plan.motions) > before:
            # the plan moved by the change of the robot's map pose
            moved = compose(plan.motions[-1], maps[-2])
            assert moved == pytest.approx(maps[-1], abs=1e-9)
    assert inputs.correction.jumps == 1
    assert len(plan.motions) >= 10
    total = np.array(maps[-1][:2]) - np.array(maps[19][:2])
    assert np.hypot(*total) == pytest.approx(0.2, abs=0.03)


@pytest.mark.parametrize('timed, label, jump, within, seeds', [
    (True, 'across', (0.0, 0.2), 3.0, (0, 1, 2)), (True, 'along', (0.2, 0.0), 3.0, (0, 1, 2)),
    (True, 'diagonal', (0.2 / math.sqrt(2), 0.2 / math.sqrt(2)), 3.0, (0, 1, 2)),
    (False, 'across', (0.0, 0.2), 3.0, (0, 1, 2)),
    (False, 'diagonal', (0.2 / math.sqrt(2), 0.2 / math.sqrt(2)), 3.0, (0, 1, 2))])
def test_a_relocalisation_is_recovered_within_the_acceleration_limits(timed, label, jump, within,
                                                                      seeds):
    """A 0.2 m jump of map->odom 12 s into a 0.2 m/s line (bench_navigation.py, table 2):
    the correction is taken at once, the plan is moved with the robot (an untimed path: planned
    along a timing of its own from where its virtual-time reference is) and replans the
    approach with its command changes within the acceleration limits. Without localiser noise it
    is back under 2 cm for good (untimed: from the line) within ``within`` s (measured 2.6 s timed
    across and diagonal, 2.1 s along; the law alone took 9 s to more than 10 s), also through
    the untimed path's return to its virtual-time reference a horizon later. With the
    localiser's noise (2 cm, 2 cm, 0.01 rad at 10 Hz) on every seed it is under 2 cm within
    ``within`` s and stays under 3 cm: what is left after the approach is that noise through the
    loop, which takes one seed in five over 2 cm for a second or two (24 seeds timed: up to
    2.6 cm with the band of a_max tau, 2.8 cm with the band of the base's period gain)."""
    offset = (1.0, 0.0, 0.3)
    s = np.arange(0.0, 5.0 + 1e-9, 0.05)
    line = Trajectory('line', s / 0.2, s, np.zeros_like(s), np.zeros_like(s))
    if not timed:
        line = Trajectory.from_path('line', line.x, line.y, line.theta)
    start = compose(inverse(offset), line.initial_pose())
    jumped = (offset[0] + jump[0], offset[1] + jump[1], offset[2])
    for seed in (None,) + tuple(seeds):
        noise = (0.0, 0.0, 0.0) if seed is None else (0.02, 0.02, 0.01)
        run = run_navigation(line, LIMITS, start, offset=offset, noise=noise,
                             jumps=[(12.0, jumped)], seed=seed or 0)
        if timed:
            xr, yr, _, _, _ = line.sample(run.times)
            error = np.hypot(run.map_poses[:, 0] - xr, run.map_poses[:, 1] - yr)
        else:
            error = np.abs(run.map_poses[:, 1])
        after = run.times >= 12.0
        # the jump did move the path (untimed: by its component across the line)
        assert error[after][:3].max() > 0.75 * (math.hypot(*jump) if timed else abs(jump[1]))
        end = line.duration if timed else line.length / run.tracker.settings.path_speed
        late = (run.times >= 12.0 + within) & (run.times <= end - 2.0)
        assert late.sum() > 20, (label, seed)
        if seed is None:
            assert error[late].max() < 0.02, label
        else:
            approached = after & (run.times <= 12.0 + within)
            assert error[approached].min() < 0.02 and error[late].max() < 0.03, (label, seed)
        period = run.tracker.tracker.sample_time
        steps = np.abs(np.diff(run.commands, axis=0)) / period
        # from the jump until well after the approach's horizon (the limit on command changes
        # ends 4 s after the last move of the plan, about 16 s)
        during = (run.times[1:] > 11.5) & (run.times[1:] < 24.0)
        assert steps[during, 0].max() <= LIMITS.max_linear_acceleration * (1 + 1e-9)
        assert steps[during, 1].max() <= LIMITS.max_angular_acceleration * (1 + 1e-9)


def test_a_whole_relocalisation_moves_the_plan_by_the_correction_s_change():
    """Without noise: the motions handed to the plan while a 0.2 m jump is absorbed compose to
    the change of the correction from before the jump to the end (its last step included)."""
    from robust_tracker.control.navigation import NavigationInputs
    from robust_tracker.control.safety import load_safety_settings
    settings = load_localization_settings()
    inputs = NavigationInputs(settings, load_safety_settings(), localizing=True)
    plan = _PlanMoves()
    robot = (1.0, 0.5, 0.2)
    before = None
    for k in range(80):
        t = 0.1 * k
        inputs.add_odometry(t, robot)
        seen = compose((0.0, 0.2, 0.0), robot) if k >= 20 else robot
        inputs.correction.add_localization(t, seen, t)
        inputs.correction.advance(0.1, robot)
        inputs.control_pose(robot, True, plan)
        if k == 19:
            before = inputs.correction.applied
    assert not inputs.correction.relocalising and inputs.correction.jumps == 1
    total = (0.0, 0.0, 0.0)
    for motion in plan.motions:
        total = compose(motion, total)
    expected = compose(inputs.correction.applied, inverse(before))
    assert total == pytest.approx(expected, abs=1e-12)
    assert math.hypot(expected[0], expected[1]) == pytest.approx(0.2, abs=1e-6)


def test_the_tracker_plans_only_while_it_follows_the_plan():
    """HinfTracker.plans (what NavigationInputs.advance takes a relocalisation at once for):
    True while a path is tracked along its plan (a timed path, an untimed one along its timing
    from the first step; not with feedforward: lag), and False from the arrival at the path's
    end, where the law steers to the final pose and no plan would take the jump; move_frame
    then leaves the plan alone. NavigationTracker.plans follows it."""
    timed = straight()
    untimed = Trajectory.from_path('line', timed.x, timed.y, timed.theta)
    tracker = make_hinf_tracker(LIMITS)
    period = tracker.sample_time
    tracker.reset(untimed, (0.0, 0.0, 0.0), 0.0)
    assert not tracker.plans                        # its timing is given at the first step
    tracker.step(0.0, (0.0, 0.0, 0.0))
    assert tracker.plans and tracker.trajectory.timed
    lag = make_hinf_tracker(LIMITS, feedforward='lag')
    lag.reset(untimed, (0.0, 0.0, 0.0), 0.0)
    lag.step(0.0, (0.0, 0.0, 0.0))
    assert not lag.plans and not lag.trajectory.timed
    navigation = NavigationTracker(make_hinf_tracker(LIMITS), load_navigation_settings())
    navigation.reset(timed, (0.0, 0.0, 0.0), 0.0)
    pose = [0.0, 0.0, 0.0]
    seen = []
    for k in range(int((timed.duration + 5.0) / period)):
        v, w = navigation.step(k * period, tuple(pose))
        seen.append((navigation.tracker.mode, navigation.plans, navigation.tracker.plans))
        pose[0] += v * period * math.cos(pose[2])
        pose[1] += v * period * math.sin(pose[2])
        pose[2] += w * period
    assert seen[0] == ('tracking', True, True)
    assert all(plans == (mode == 'tracking') and outer == plans for mode, plans, outer in seen)
    assert seen[-1][0] == 'arriving'
    inner = navigation.tracker
    nominal = inner._planner.pose
    navigation.move_frame((0.0, 0.2, 0.0))
    assert inner._planner.pose == nominal and inner._approach == 0


def test_the_plan_moves_only_while_the_preview_plans_and_a_safety_stop_brakes_freely():
    """HinfTracker.move_frame: on a timed path, and on an untimed one along its timing, the
    nominal base moves with the frame, the commands then change by at most the acceleration
    limits per period, except that a safety stop (speed scale 0) brakes as promptly as without
    the move; a new path ends the approach."""
    timed = straight()
    untimed = Trajectory.from_path('line', timed.x, timed.y, timed.theta)
    period = make_hinf_tracker(LIMITS).sample_time

    def driven(trajectory, seconds=3.0):
        tracker = make_hinf_tracker(LIMITS)
        tracker.reset(trajectory, (0.0, 0.0, 0.0), 0.0)
        pose = [0.0, 0.0, 0.0]
        for k in range(int(seconds / period)):
            v, w = tracker.step(k * period, tuple(pose))
            pose[0] += v * period
        return tracker, tuple(pose), int(seconds / period)

    tracker, pose, k = driven(untimed)
    nominal = tracker._planner.pose
    tracker.move_frame((0.0, 0.2, 0.0))
    assert tracker.trajectory.timed and tracker._approach > 0
    assert tracker._planner.pose[:2] == pytest.approx((nominal[0], nominal[1] + 0.2), abs=1e-12)

    tracker, pose, k = driven(timed)
    nominal = tracker._planner.pose
    tracker.move_frame((0.0, 0.2, 0.0))
    assert tracker._planner.pose[:2] == pytest.approx((nominal[0], nominal[1] + 0.2), abs=1e-12)
    # the robot's pose moved alike: the next commands change by at most a_max T0
    moved = (pose[0], pose[1] + 0.2, pose[2])
    last = tracker.last_command
    v, w = tracker.step(k * period, moved)
    assert abs(v - last[0]) <= LIMITS.max_linear_acceleration * period * (1 + 1e-9)
    assert abs(w - last[1]) <= LIMITS.max_angular_acceleration * period * (1 + 1e-9)
    # a safety stop while the approach lasts brakes as it would without the move
    free, _, _ = driven(timed)
    braked = tracker.step((k + 1) * period, moved, speed_scale=0.0)
    unmoved = free.step(k * period, pose, speed_scale=0.0)
    assert free.last_command[0] > LIMITS.max_linear_acceleration * period     # it was moving
    assert abs(braked[0]) <= abs(unmoved[0]) + 0.02
    assert tracker._approach > 0
    tracker.reset(timed, moved, (k + 2) * period)
    assert tracker._approach == 0


def _untimed_driven(path, seconds, tracker=None):
    """A NavigationTracker driven along the untimed ``path`` on the kinematics for ``seconds``."""
    navigation = tracker or navigation_tracker()
    navigation.reset(path, (0.0, 0.0, 0.0), 0.0)
    period = navigation.sample_time
    pose = [0.0, 0.0, 0.0]
    k = 0
    for k in range(int(round(seconds / period))):
        _drive(navigation, pose, k * period)
    return navigation, pose, k + 1


def _drive(navigation, pose, t):
    """One step of ``navigation`` at ``t``, the pose (a list) moved by the command (eq. (1))."""
    period = navigation.sample_time
    v, w = navigation.step(t, tuple(pose))
    pose[0] += v * period * math.cos(pose[2])
    pose[1] += v * period * math.sin(pose[2])
    pose[2] += w * period
    return v, w


def test_an_untimed_path_plans_the_approach_along_a_timing_of_its_own():
    """An untimed path under the preview is tracked along a timing of its own from the first
    step: from the robot's foot and the base's speed (at rest: 0), growing by at most what the
    base gains in a sample at its acceleration limit up to path_speed, over two horizons at
    most (a bounded cost), timed afresh, continuously, once one is left. A relocalisation
    times it afresh from where its reference was and moves the plan (the approach: command
    changes within a_max T0); arriving, there is no timing to give and the relocalisation is
    absorbed at the bounded rate."""
    path = straight(length=4.0, timed=False)
    navigation = navigation_tracker()
    navigation.reset(path, (0.0, 0.0, 0.0), 0.0)
    inner = navigation.tracker
    period, speed = navigation.sample_time, inner.settings.path_speed
    steps = inner._planner.steps
    pose = [0.0, 0.0, 0.0]
    _drive(navigation, pose, 0.0)
    timing = inner.trajectory
    assert timing.timed and inner.plans and navigation.plans
    assert timing.x[0] == pytest.approx(0.0, abs=1e-9)
    speeds = np.diff(timing.x) / np.diff(timing.t)
    # what the base gains in a period on a command at the band's edge (the simulator's own)
    simulator = PioneerSimulator(LIMITS)
    simulator.command(LIMITS.max_linear_acceleration * period /
                      (1.0 - math.exp(-period / LIMITS.velocity_time_constant)), 0.0, 0.0)
    simulator.step(period)
    rise = simulator.velocity[0]
    assert speeds[0] == pytest.approx(rise, rel=1e-6)
    assert np.diff(speeds).max() <= rise * (1 + 1e-9) and speeds.max() == pytest.approx(speed)
    assert timing.duration == pytest.approx((2 * steps + 1) * period, rel=1e-9)
    k, retimed = 1, []
    while len(retimed) < 2:
        before = inner.trajectory
        arc = navigation.reference_arc
        _drive(navigation, pose, k * period)
        k += 1
        if inner.trajectory is not before:
            retimed.append(k)
            # afresh from where the reference was, at its speed there
            assert inner.trajectory.x[0] == pytest.approx(arc, abs=1e-9)
            assert np.diff(inner.trajectory.x[:2])[0] / period == pytest.approx(speed, rel=1e-6)
    assert retimed[1] - retimed[0] == pytest.approx(steps + 1, abs=1)
    # a relocalisation: timed afresh, the plan moved with the robot, the approach
    arc, nominal = navigation.reference_arc, inner._planner.pose
    navigation.move_frame((0.0, 0.2, 0.0))
    pose[1] += 0.2
    assert inner.trajectory.x[0] == pytest.approx(arc, abs=1e-9)
    assert inner._planner.pose[:2] == pytest.approx((nominal[0], nominal[1] + 0.2), abs=1e-12)
    changes = []
    for j in range(steps + 12):
        last = navigation.last_command
        v, w = _drive(navigation, pose, (k + j) * period)
        changes.append((v - last[0], w - last[1]))
    changes = np.abs(np.array(changes))
    assert changes[:, 0].max() <= LIMITS.max_linear_acceleration * period * (1 + 1e-9)
    assert changes[:, 1].max() <= LIMITS.max_angular_acceleration * period * (1 + 1e-9)
    assert changes[:, 1].max() > 0.5 * LIMITS.max_angular_acceleration * period   # it turned
    assert inner.plans and abs(pose[1]) < 0.05
    # arriving: no timing to give, the relocalisation is absorbed at the bounded rate
    for j in range(400):
        _drive(navigation, pose, (k + 100 + j) * period)
        if inner.mode != 'tracking':
            break
    assert inner.mode != 'tracking' and not navigation.plans
    nominal = inner._planner.pose
    navigation.move_frame((0.0, 0.2, 0.0))
    assert inner._planner.pose == nominal


def test_the_timing_of_an_untimed_path_slows_into_a_turn_as_its_reference_does():
    """The timing given after a relocalisation runs at the virtual-time reference's speed while
    the robot keeps up: path_speed on the straight, slowed by cos(corner_slowdown x turn) into
    the vertex of an L-shaped polyline, and no faster anywhere."""
    x = np.concatenate((np.arange(0.0, 2.0, 0.05), np.full(40, 2.0)))
    y = np.concatenate((np.zeros(40), np.arange(0.0, 2.0, 0.05)))
    path = Trajectory.from_path('corner', x, y)
    navigation, pose, k = _untimed_driven(path, 3.0)
    inner = navigation.tracker
    navigation.move_frame((0.0, 0.05, 0.0))
    pose[1] += 0.05
    _drive(navigation, pose, k * inner.sample_time)
    timing = inner.trajectory
    assert timing.timed
    speeds = np.diff(timing.arc_lengths) / np.diff(timing.t)
    settings = inner.settings
    assert speeds.max() <= settings.path_speed * (1 + 1e-9)
    assert speeds[0] == pytest.approx(settings.path_speed, rel=1e-6)
    slowest = speeds.min()
    assert slowest < 0.5 * settings.path_speed
    assert slowest == pytest.approx(settings.path_speed * math.cos(
        settings.corner_slowdown * 0.5 * math.pi), rel=0.05)


def test_an_untimed_path_without_the_preview_keeps_the_bounded_rate():
    """With feedforward 'lag' there is no plan to time: NavigationTracker.plans stays False
    on an untimed path and move_frame changes nothing."""
    tracker = NavigationTracker(make_hinf_tracker(LIMITS, feedforward='lag'),
                                load_navigation_settings())
    navigation, pose, k = _untimed_driven(straight(timed=False), 3.0, tracker)
    assert not navigation.plans
    navigation.move_frame((0.0, 0.2, 0.0))
    _drive(navigation, pose, k * navigation.sample_time)
    assert not navigation.tracker.trajectory.timed and not navigation.plans
