"""The navigation workflows over real DDS (docs/navigation.md): pioneer_sim_node + tracker_node,
the test publishing the paths and driving the simulator's localiser and obstacles at run time.

One launch (pair of processes, a domain of its own) per scenario:

* map frame: the circle tracked in the odom frame, then in a map frame offset by (1 m, 0,
  0.3 rad) with AMCL-like noise, then a line during which the localiser jumps by 0.2 m;
* parking: the parking manoeuvre timed, then untimed, both with goal_heading_tolerance;
* safety stop: a box placed on a line path and removed, a person crossing it, a stale scan.
"""
import math
import os
import time

import numpy as np
import pytest

rclpy = pytest.importorskip('rclpy')
from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from geometry_msgs.msg import Twist  # noqa: E402
from nav_msgs.msg import Odometry, Path  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.qos import qos_profile_sensor_data  # noqa: E402

from robust_tracker.evaluate.closed_loop import evaluate  # noqa: E402
from robust_tracker.evaluate.metrics import tracking_metrics  # noqa: E402
from robust_tracker.nodes.conversions import (pose_from_odometry, stamp_to_seconds,  # noqa: E402
                                              trajectory_to_path)
from robust_tracker.nodes.tracker_node import PATH_QOS  # noqa: E402
from robust_tracker.processes import NodeProcess, stop_all  # noqa: E402
from robust_tracker.reference.cusps import split_at_cusps  # noqa: E402
from robust_tracker.reference.frames import compose, inverse, relative_pose  # noqa: E402
from robust_tracker.reference.trajectories import Trajectory, builtin_trajectory  # noqa: E402
from robust_tracker.sim.obstacles import box_gap, obstacle_rows  # noqa: E402
from robust_tracker.sim.robot import load_robot_limits  # noqa: E402
from ros_probe import ProbeNode  # noqa: E402
from test_tracker_node import commands_within_reach_of_the_base, value_of  # noqa: E402

OFFSET = (1.0, 0.0, 0.3)     # m, m, rad: the simulated map->odom transform
JUMP = 0.2                   # m, the relocalisation, across the line
START_DELAY = 5.0            # s from publication to a timed path's first pose (discovery)
LATER_DELAY = 2.0            # s, the same for a later path of the same launch
FOOTPRINT = (0.44, 0.38)     # m, the simulated robot's body
PERIOD = 0.1                 # s, the controller's T0


class Loop(ProbeNode):
    """pioneer_sim_node + tracker_node in a domain of their own, and a probe node recording
    ground truth, commands and diagnostics, publishing paths and setting the simulator's
    parameters."""

    def __init__(self, logs, offset, sim_parameters, tracker_parameters):
        domain = (int(os.environ['ROS_DOMAIN_ID']) - 10 + offset) % 90 + 10
        env = dict(os.environ, PYTHONUNBUFFERED='1', ROS_DOMAIN_ID=str(domain))
        self.context = rclpy.context.Context()
        rclpy.init(context=self.context, domain_id=domain)
        super().__init__(self.context, 'navigation_probe')
        self.truth, self.commands, self.statuses = [], [], []
        self.node.create_subscription(Odometry, 'ground_truth', lambda m: self.truth.append(
            (stamp_to_seconds(m.header.stamp),) + pose_from_odometry(m)), qos_profile_sensor_data)
        self.node.create_subscription(Twist, 'cmd_vel', lambda m: self.commands.append(
            (time.monotonic(), m.linear.x, m.angular.z, self.now())), 20)
        self.node.create_subscription(DiagnosticArray, '/diagnostics',
                                      lambda m: self.statuses.extend(m.status), 20)
        self.path_pub = self.node.create_publisher(Path, 'path', PATH_QOS)
        self._client = None
        self.processes = [
            NodeProcess('pioneer_sim_node', parameters=sim_parameters, env=env, log_dir=logs),
            NodeProcess('tracker_node', parameters=dict(tracker_parameters,
                                                        shutdown_ack_timeout=0.2),
                        env=env, log_dir=logs)]
        # up, and the tracker subscribed to the probe's paths (a path it discovers late would
        # start late, shifted to its arrival)
        if not self.spin_until(lambda: self.truth and self.commands and
                               self.path_pub.get_subscription_count() > 0, 30.0):
            logs = self.logs()
            self.close()          # no process outlives a failed start
            raise AssertionError('simulator or tracker did not start:\n' + logs)

    def now(self):
        return self.node.get_clock().now().nanoseconds * 1e-9

    def pose(self):
        return self.truth[-1][1:]

    def publish(self, trajectory, frame, timed=True, delay=START_DELAY):
        """Publish ``trajectory`` in ``frame``, its first pose due ``delay`` from now (timed);
        returns that time (a later path of a launch needs no time for discovery)."""
        start = self.now() + delay
        self.path_pub.publish(trajectory_to_path(trajectory, frame, start, timed=timed))
        return start

    def goal(self, timeout):
        """Wait until the tracker reports tracking and then goal_reached on /diagnostics (the
        path just published reached its goal)."""
        first = len(self.statuses)

        def reached():
            states = [status.message.split(';')[0] for status in self.statuses[first:]]
            return 'goal_reached' in states[next((i for i, state in enumerate(states)
                                                  if state != 'goal_reached'), len(states)):]
        return self.spin_until(reached, timeout)

    def set_sim(self, **values):
        """Set pioneer_sim_node parameters (run-time obstacles, localisation jumps); returns the
        probe's clock when the simulator confirmed."""
        from rcl_interfaces.srv import SetParameters
        if self._client is None:
            self._client = self.node.create_client(SetParameters,
                                                   '/pioneer_sim_node/set_parameters')
            assert self._client.wait_for_service(timeout_sec=5.0)
        parameters = [Parameter(name, Parameter.Type.BOOL, value) if isinstance(value, bool) else
                      Parameter(name, Parameter.Type.DOUBLE_ARRAY, [float(v) for v in value])
                      for name, value in values.items()]
        future = self._client.call_async(SetParameters.Request(
            parameters=[p.to_parameter_msg() for p in parameters]))
        assert self.spin_until(future.done, 5.0)
        assert all(r.successful for r in future.result().results), future.result().results
        return self.now()

    def logs(self, lines=12):
        return '\n'.join('--- %s\n%s' % (p.name, p.log_tail(lines)) for p in self.processes)

    def close(self):
        """Stop the processes: ({name: exit code}, the tracker's whole log)."""
        codes = stop_all(self.processes)
        with open(self.processes[1].log_path) as handle:
            text = handle.read()
        super().close()
        rclpy.shutdown(context=self.context)
        return codes, text


def samples(loop, start, end):
    """Ground-truth rows (stamp, x, y, theta) with start <= stamp <= end."""
    rows = np.array(loop.truth)
    return rows[(rows[:, 0] >= start) & (rows[:, 0] <= end)]


def in_map(rows, offset):
    """Ground-truth rows' poses in the map frame of the map->odom transform ``offset``."""
    return np.array([compose(offset, row[1:4]) for row in rows])


# ---------------------------------------------------------------------------------------------
# map frame
# ---------------------------------------------------------------------------------------------
@pytest.fixture(scope='module')
def map_run(tmp_path_factory):
    circle = builtin_trajectory('circle')
    start = compose(inverse(OFFSET), circle.initial_pose())   # on the circle, in the map frame
    loop = Loop(str(tmp_path_factory.mktemp('map')), 15, {
        'initial_x': start[0], 'initial_y': start[1], 'initial_theta': start[2],
        'localization_offset': '[%r, %r, %r]' % OFFSET, 'seed': 7},
        {'localization_topic': 'localization'})
    result = {}
    try:
        # the same circle, in the odom frame (where the robot starts), then in the map frame
        odom_circle = Trajectory('circle_odom', circle.t, *np.array(
            [compose(inverse(OFFSET), p) for p in zip(circle.x, circle.y, circle.headings)]).T)
        for label, trajectory, frame, delay in (('odom', odom_circle, 'odom', START_DELAY),
                                                ('map', circle, 'map', LATER_DELAY)):
            begin = loop.publish(trajectory, frame, delay=delay)
            assert loop.goal(delay + circle.duration + 20.0), loop.logs()
            result[label] = (begin, loop.now())
        # a straight line in the map frame from where the robot is; the localiser jumps by JUMP
        # across it 6 s after its start
        x0, y0, heading = compose(OFFSET, loop.pose())
        s = np.arange(0.0, 5.0 + 1e-9, 0.05)
        line = Trajectory('line', s / 0.2, x0 + s * math.cos(heading), y0 + s * math.sin(heading),
                          np.full(s.size, heading))
        begin = loop.publish(line, 'map', delay=LATER_DELAY)
        loop.spin_until(lambda: loop.now() >= begin + 6.0, LATER_DELAY + 10.0)
        across = (-math.sin(heading) * JUMP, math.cos(heading) * JUMP)
        jumped = (OFFSET[0] + across[0], OFFSET[1] + across[1], OFFSET[2])
        jump = loop.set_sim(localization_offset=jumped)
        assert loop.goal(line.duration + 20.0), loop.logs()
        result['line'] = (begin, jump, line, jumped)
    finally:
        codes, text = loop.close()
    return result, loop, codes, text


def test_map_frame_runs_end_cleanly(map_run):
    _, _, codes, text = map_run
    assert set(codes.values()) == {0}, text
    assert 'not used' not in text, text          # no localisation refused


def localiser_noise_floor():
    """Radial RMS [m] the localiser's white noise leaves in the correction: the simulator's
    per-axis std at its rate through the correction's low-pass (gain g = 1 - exp(-dt /
    filter_time), variance ratio g / (2 - g)), over x and y."""
    from robust_tracker.config import config_path, load_yaml, ros_parameters
    from robust_tracker.control.localization import load_localization_settings
    path = config_path('pioneer_sim_node.yaml')
    sim = ros_parameters(load_yaml(path), path)
    noise, rate = sim['localization_noise'], sim['localization_rate']
    gain = 1.0 - math.exp(-1.0 / rate / load_localization_settings().filter_time)
    return math.hypot(noise[0], noise[1]) * math.sqrt(gain / (2.0 - gain))


def test_map_frame_path_tracks_as_the_odom_frame_up_to_the_localisers_noise(map_run):
    """RMS of the circle in the map frame (offset and noise) against the same circle in the odom
    frame (this launch's run, or the offline evaluator's envelope over the control phase when
    that is larger: the phase alone moves the circle's RMS by +-10 %). What the map frame adds,
    in quadrature, is no more than the localiser's noise left in the correction: an offset,
    heading or stamp mis-applied would add a bias on top.

    The issue's 10 % is met on the benchmark's abrupt path (bench/bench_navigation.py), not on
    this circle started on its path: its 6-7 mm RMS is small enough that the noise floor of the
    simulated localiser (2 cm at 10 Hz through the 2 s low-pass: ~4.5 mm) alone is +20 %
    (docs/navigation.md)."""
    result, loop, _, text = map_run
    circle = builtin_trajectory('circle')
    offline = [evaluate('hinf', circle, lead_time=START_DELAY + PERIOD * k / 5)[1]
               for k in range(5)]
    figures = {}
    for label in ('odom', 'map'):
        begin, goal = result[label]      # up to the goal: the next path follows 2 s after it
        rows = samples(loop, begin, min(goal, begin + circle.duration + 5.0))
        poses = in_map(rows, OFFSET)       # the odom run in the map frame too: the same circle
        figures[label] = tracking_metrics(rows[:, 0] - begin, poses[:, 0], poses[:, 1], circle)
    key = 'rms_position_error_m'
    odom = max(figures['odom'][key], max(run[key] for run in offline))
    added = math.sqrt(max(0.0, figures['map'][key] ** 2 - odom ** 2))
    floor = localiser_noise_floor()
    print('circle over DDS: RMS position %.1f mm in the map frame, %.1f in the odom frame '
          '(offline up to %.1f), added %.1f mm against a noise floor of %.1f mm; cross-track '
          '%.1f and %.1f mm' % (
              1e3 * figures['map'][key], 1e3 * figures['odom'][key],
              1e3 * max(run[key] for run in offline), 1e3 * added, 1e3 * floor,
              1e3 * figures['map']['rms_cross_track_error_m'],
              1e3 * figures['odom']['rms_cross_track_error_m']))
    # 1.5: the RMS of a noise correlated over 2 s, taken over a 25 s run, scatters by ~+-25 %
    assert added <= 1.5 * floor, (figures, text)


def test_relocalisation_jump_is_absorbed_within_the_acceleration_limits(map_run):
    result, loop, _, text = map_run
    begin, jump, line, jumped = result['line']
    limits = load_robot_limits()
    window = [(t, v, w) for t, v, w, clock in loop.commands if jump - 1.0 <= clock <= jump + 6.0]
    assert len(window) > 50, text
    # every command within what the base can follow (the control law's own bound) ...
    assert commands_within_reach_of_the_base(
        [c[:3] for c in loop.commands], window[0][0], PERIOD), text
    # ... and no step from one command to the next beyond the acceleration limits
    steps = np.abs(np.diff(np.array([c[1:] for c in window]), axis=0)) / PERIOD
    # (the tracker holds each step at the limit after a relocalisation; 1e-9: floating point)
    assert steps[:, 0].max() <= limits.max_linear_acceleration * (1 + 1e-9), (steps.max(axis=0), text)
    assert steps[:, 1].max() <= limits.max_angular_acceleration * (1 + 1e-9), (steps.max(axis=0), text)
    # the robot is back on the path in the new map frame
    rows = samples(loop, jump, begin + line.duration)
    poses = in_map(rows, jumped)
    xr, yr, _, _, _ = line.sample(rows[:, 0] - begin)
    error = np.hypot(poses[:, 0] - xr, poses[:, 1] - yr)
    assert error[0] > 0.15, error[:5]          # the jump did move the path
    # the plan's approach takes under 3 s across (bench); before the path's end, where the
    # robot brakes ahead of the reference (the feed-forward one lag ahead)
    late = (rows[:, 0] >= jump + 12.0) & (rows[:, 0] <= begin + line.duration - 2.0)
    assert late.sum() > 20 and error[late].max() < 0.02, (error[late], text)


def test_relocalisation_error_back_under_2cm_within_4s(map_run):
    """Over DDS, the 0.2 m jump across the line: the correction taken at once and the plan moved
    with the robot approach the path, within 2 cm of it for good 4 s after the jump was asked of
    the simulator (measured 2.8 s on a quiet machine, the simulator's and the localiser's latency
    included; with 3.5 s it failed once by 0.1 mm in the full suite, whose load slows the
    nodes). The issue's 3 s is asserted on the offline runs, test_navigation.py, which are
    deterministic: 2.6-2.7 s."""
    result, loop, _, _ = map_run
    begin, jump, line, jumped = result['line']
    rows = samples(loop, jump + 4.0, begin + line.duration - 2.0)
    poses = in_map(rows, jumped)
    xr, yr, _, _, _ = line.sample(rows[:, 0] - begin)
    assert np.hypot(poses[:, 0] - xr, poses[:, 1] - yr).max() < 0.02


# ---------------------------------------------------------------------------------------------
# parking
# ---------------------------------------------------------------------------------------------
@pytest.fixture(scope='module')
def parking_run(tmp_path_factory):
    parking = builtin_trajectory('parking')
    loop = Loop(str(tmp_path_factory.mktemp('parking')), 30,
                {'start_at_trajectory': 'parking'}, {'goal_heading_tolerance': 0.02})
    runs = []
    try:
        begin = loop.publish(parking, 'odom')
        assert loop.goal(START_DELAY + parking.duration + 30.0), loop.logs()
        runs.append(('timed', parking, begin, loop.now()))
        # the same manoeuvre untimed, moved to start where the robot stands
        here = loop.pose()
        origin = parking.initial_pose()
        moved = np.array([compose(here, relative_pose(origin, p)) for p in
                          zip(parking.x, parking.y, parking.headings)])
        untimed = Trajectory.from_path('parking', moved[:, 0], moved[:, 1], moved[:, 2])
        begin = loop.now()
        loop.path_pub.publish(trajectory_to_path(untimed, 'odom', begin, timed=False))
        assert loop.goal(60.0), loop.logs()
        runs.append(('untimed', untimed, begin, loop.now()))
    finally:
        codes, text = loop.close()
    return runs, loop, codes, text


def test_parking_timed_and_untimed_stays_on_the_path_and_ends_on_the_heading(parking_run):
    runs, loop, codes, text = parking_run
    assert set(codes.values()) == {0}, text
    for label, path, begin, end in runs:
        rows = samples(loop, begin, end)
        _, distance, segment, _, _ = path.project(rows[:, 1], rows[:, 2])
        assert distance.max() <= 0.03, (label, distance.max(), text)
        x, y, heading = path.final_pose()
        last = rows[-1]
        print('parking %s over DDS: at most %.1f mm off the path, ends %.1f mm and %.3f rad from '
              'its end' % (label, 1e3 * distance.max(), 1e3 * math.hypot(last[1] - x, last[2] - y),
                           abs(math.remainder(last[3] - heading, 2.0 * math.pi))))
        assert math.hypot(last[1] - x, last[2] - y) <= 0.02, (label, last, text)
        assert abs(math.remainder(last[3] - heading, 2.0 * math.pi)) <= 0.05, (label, last, text)
        # no spin at a cusp: within 0.3 m of one the heading stays near the path's
        deviation = np.abs(np.angle(np.exp(1j * (rows[:, 3] - path.headings[segment]))))
        for piece in split_at_cusps(path)[:-1]:
            cx, cy, _ = piece.trajectory.final_pose()
            near = np.hypot(rows[:, 1] - cx, rows[:, 2] - cy) < 0.3
            assert near.any() and deviation[near].max() < 0.3, (label, deviation[near].max())


def test_parking_backwards_stretches_are_driven_backwards(parking_run):
    runs, loop, _, text = parking_run
    _, path, begin, end = runs[0]
    directions = path.travel_directions
    for t, v, _, clock in loop.commands:
        tau = clock - begin
        if 0.5 < tau < path.duration - 0.5:
            i = min(int(np.searchsorted(path.t, tau)) - 1, len(directions) - 1)
            backwards = directions[max(i - 12, 0):i + 13]      # 0.6 s either side: the lag
            if np.all(backwards < 0):
                assert v <= 0.01, (tau, v)
            elif np.all(backwards > 0):
                assert v >= -0.01, (tau, v)


# ---------------------------------------------------------------------------------------------
# safety stop
# ---------------------------------------------------------------------------------------------
BOX = (2.0, 0.0, 0.3, 0.3)         # m, on the line, placed after the start
PERSON = 0.4                       # m, the crossing person's box
PERSON_X = 4.8                     # m, where the person crosses the line
PERSON_SPEED = 0.2                 # m/s


def footprint_gap(row, box):
    return box_gap(np.concatenate((row[1:4], FOOTPRINT)), box)


@pytest.fixture(scope='module')
def safety_run(tmp_path_factory):
    loop = Loop(str(tmp_path_factory.mktemp('safety')), 60, {'seed': 5},
                {'safety_scan_topic': 'scan'})
    events = {}
    try:
        s = np.arange(0.0, 7.0 + 1e-9, 0.05)
        line = Trajectory('line', s / 0.2, s, np.zeros(s.size), np.zeros(s.size))
        begin = loop.publish(line, 'odom')
        loop.spin_until(lambda: loop.now() >= begin + 1.0, START_DELAY + 5.0)
        events['box placed'] = loop.set_sim(obstacles=BOX)
        # stopped in front of it: no command for 2 s
        assert loop.spin_until(lambda: loop.commands[-1][1] == 0.0 and loop.pose()[0] > 1.0,
                               30.0), loop.logs()
        loop.spin_for(2.0)
        events['box removed'] = loop.set_sim(obstacles=[])
        # the person walks across the line from 1 m beside it once the robot is 1.6 m from the
        # crossing (entering the swept strip about 0.6 m ahead of the robot)
        assert loop.spin_until(lambda: loop.pose()[0] > PERSON_X - 1.6, 30.0), loop.logs()
        y, last = -1.0, time.monotonic()
        events['person'] = []
        while y < 1.0:
            loop.spin_for(0.1)
            y += PERSON_SPEED * (time.monotonic() - last)
            last = time.monotonic()
            events['person'].append((loop.set_sim(obstacles=(PERSON_X, y, PERSON, PERSON)), y))
        loop.set_sim(obstacles=[])
        # a stale scan stops the robot: the laser off for 2 s
        events['scan off'] = loop.set_sim(publish_scan=False)
        loop.spin_for(2.0)
        events['scan on'] = loop.set_sim(publish_scan=True)
        assert loop.goal(60.0), loop.logs()
        events['line'] = (line, begin)
    finally:
        codes, text = loop.close()
    return events, loop, codes, text


def moving_again(rows, since):
    """Seconds after ``since`` until the robot's true speed exceeds 2 cm/s."""
    speed = np.hypot(np.diff(rows[:, 1]), np.diff(rows[:, 2])) / np.maximum(np.diff(rows[:, 0]),
                                                                           1e-6)
    moving = np.flatnonzero((rows[1:, 0] >= since) & (speed > 0.02))
    return rows[1:][moving[0], 0] - since if moving.size else math.inf


def test_safety_box_stops_the_robot_short_of_it_and_it_goes_on_when_removed(safety_run):
    events, loop, codes, text = safety_run
    assert set(codes.values()) == {0}, text
    box = obstacle_rows(BOX)[0]
    rows = samples(loop, events['box placed'], events['box removed'])
    gaps = [footprint_gap(row, box) for row in rows]
    assert min(gaps) >= 0.15, (min(gaps), text)
    assert 'collision' not in text, text
    after = samples(loop, events['box removed'] - 1.0, events['box removed'] + 5.0)
    assert moving_again(after, events['box removed']) <= 1.0, text
    # the box's stop says why (a stop before the first scan has arrived, 'scan stale: none on
    # /scan yet', may come first: the node can start before the simulator's scans reach it)
    stopped = [s for s in loop.statuses if s.message.startswith('safety_stop')]
    assert any('obstacle' in value_of(s, 'stop reason') for s in stopped), [
        s.message for s in stopped[:5] + loop.statuses[-10:]]


def test_safety_person_crossing_stops_the_robot_short_of_them(safety_run):
    events, loop, _, text = safety_run
    person = events['person']
    begin, end = person[0][0], person[-1][0]
    rows = samples(loop, begin, end + 1.0)
    gaps = []
    for row in rows:
        k = min(np.searchsorted([p[0] for p in person], row[0]), len(person) - 1)
        gaps.append(footprint_gap(row, obstacle_rows((PERSON_X, person[k][1], PERSON, PERSON))[0]))
    assert min(gaps) >= 0.15, (min(gaps), text)
    # stopped while the person was in the way, going on within 1 s of them leaving it
    clear = next(t for t, y in person if y - 0.5 * PERSON > 0.5 * FOOTPRINT[1] + 0.02)
    speed = np.hypot(np.diff(rows[:, 1]), np.diff(rows[:, 2])) / np.diff(rows[:, 0])
    assert (speed[rows[1:, 0] < clear] < 0.01).any(), text
    assert moving_again(rows, clear) <= 1.0, text


def test_safety_stale_scan_stops_the_robot(safety_run):
    """With the laser silent, zero commands from scan_timeout (0.5 s, config/navigation.yaml) and
    a control period or two on, the reason on /diagnostics, and on again once it scans."""
    events, loop, _, text = safety_run
    off, on = events['scan off'], events['scan on']
    late = [(clock, v, w) for _, v, w, clock in loop.commands if off + 0.9 <= clock <= on]
    assert late and all(v == 0.0 and w == 0.0 for _, v, w in late), late
    stale = [s for s in loop.statuses if s.message.startswith('safety_stop')
             and 'scan stale' in (value_of(s, 'stop reason') or '')]
    assert stale, [s.message for s in loop.statuses[-10:]]
    after = samples(loop, on - 1.0, on + 5.0)
    assert moving_again(after, on) <= 1.0
