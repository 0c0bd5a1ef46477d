"""/diagnostics of tracker_node and leader_follower_node: the pure statistics and level decisions of
robust_tracker.nodes.diagnostics, then the messages the running nodes publish over real DDS
(loopback, this run's domain): tracker_node in the loop with pioneer_sim_node and
reference_publisher on a short path (tracking -> goal reached, odometry rate, loop period), and
leader_follower_node's lock state against the synthetic laser world of test_leader_follower_node.
"""
import math
import time

import pytest

from robust_tracker.config import ConfigError, config_path
from robust_tracker.control.controller_file import load_controller
from robust_tracker.control.hinf import load_tracker_settings, resolve_controller_file
from robust_tracker.nodes import diagnostics as diag
from robust_tracker.processes import NodeProcess, stop_all

from test_leader_follower_node import LOST_TIMEOUT, START_TIMEOUT, running  # noqa: F401
from test_tracker_node import value_of


# ---------------------------------------------------------------------------------------------
# configuration
# ---------------------------------------------------------------------------------------------
def test_levels_are_diagnostic_msgs_levels():
    from diagnostic_msgs.msg import DiagnosticStatus
    assert bytes([diag.OK]) == DiagnosticStatus.OK
    assert bytes([diag.WARN]) == DiagnosticStatus.WARN
    assert bytes([diag.ERROR]) == DiagnosticStatus.ERROR


def test_packaged_thresholds_load_and_are_ordered():
    config = diag.load_diagnostics_config()
    assert config.period == 1.0 and config.window > 0.0
    t = config.tracker
    assert t.odom_age_warn < t.odom_age_error and t.odom_rate_warn > t.odom_rate_error
    assert 1.0 < t.period_max_warn < t.period_max_error and t.compute_warn < t.compute_error
    assert 'fault' in t.error_states and 'stale_odom' in t.warn_states
    assert 'tracking' not in t.warn_states + t.error_states
    assert config.leader.error_states == ('LOST',)


@pytest.mark.parametrize('old, new, words', [
    ('odom_age_error: 1.0 ', 'odom_age_error: 0.1 ', 'odom_age_error (0.1) must be at least'),
    ('odom_rate_error: 1.0 ', 'odom_rate_error: 9.0 ', 'odom_rate_error (9) must be below'),
    ('period: 1.0 ', 'period: 0.0 ', 'period must be > 0'),
    ('error_states: [LOST]', 'error_states: LOST', 'list of state names'),
    ('scan_age_warn: 0.5 ', 'scan_age_warn: .nan ', 'finite'),
])
def test_bad_thresholds_are_refused_naming_the_key(tmp_path, old, new, words):
    text = open(config_path('diagnostics.yaml')).read()
    assert old in text
    bad = tmp_path / 'diagnostics.yaml'
    bad.write_text(text.replace(old, new))
    with pytest.raises(ConfigError, match=words.replace('(', r'\(').replace(')', r'\)')):
        diag.load_diagnostics_config(str(bad))


# ---------------------------------------------------------------------------------------------
# rolling statistics
# ---------------------------------------------------------------------------------------------
def test_rolling_rate_from_spacing_and_zero_once_the_stream_stopped():
    window = diag.RollingWindow(2.0)
    assert window.rate(0.0) == 0.0
    for k in range(100):
        window.add(10.0 + 0.05 * k)                # 20 Hz until t = 14.95
    assert window.rate(14.95) == pytest.approx(20.0)
    assert window.count(14.95) == 41               # the events of [12.95, 14.95]
    assert window.rate(16.0) == pytest.approx(20.0)  # events in the window still 20 Hz apart
    assert window.rate(17.0) == 0.0                # all older than the window
    window.add(5.0)                                # the clock went back: forget the past
    assert window.count(5.0) == 1 and window.latest == 5.0


def test_rolling_intervals_mean_and_max_and_values():
    window = diag.RollingWindow(1.0)
    assert all(math.isnan(v) for v in window.intervals(0.0) + window.values(0.0))
    times = [0.0, 0.1, 0.2, 0.45, 0.55, 0.65]      # one late sample: a 0.25 s gap
    for t, compute in zip(times, [1e-3, 2e-3, 1e-3, 5e-3, 1e-3, 2e-3]):
        window.add(t, compute)
    mean, longest = window.intervals(0.65)
    assert mean == pytest.approx(0.13) and longest == pytest.approx(0.25)
    mean, largest = window.values(0.65)
    assert mean == pytest.approx(0.002) and largest == pytest.approx(0.005)
    assert window.intervals(1.5) == pytest.approx((0.1, 0.1))   # the late gap left the window
    with pytest.raises(ValueError, match='window'):
        diag.RollingWindow(0.0)


# ---------------------------------------------------------------------------------------------
# level decisions
# ---------------------------------------------------------------------------------------------
def test_above_below_and_summary():
    assert diag.above('age', 0.1, 0.25, 1.0, 's') == (diag.OK, None)
    assert diag.above('age', 0.5, 0.25, 1.0, 's') == (diag.WARN, 'age 0.500 s > 0.250 s')
    assert diag.above('age', 2.0, 0.25, 1.0, 's')[0] == diag.ERROR
    assert diag.above('age', math.inf, 0.25, 1.0, 's', missing='none yet') == (diag.ERROR,
                                                                                 'none yet')
    assert diag.below('rate', 20.0, 5.0, 1.0, 'Hz') == (diag.OK, None)
    assert diag.below('rate', 3.0, 5.0, 1.0, 'Hz') == (diag.WARN, 'rate 3.0 Hz < 5.0 Hz')
    assert diag.below('rate', math.nan, 5.0, 1.0, 'Hz')[0] == diag.ERROR
    assert diag.summary('tracking', diag.OK, [(diag.OK, None)]) == (diag.OK, 'tracking')
    level, message = diag.summary('stale_odom', diag.WARN, [(diag.ERROR, 'age 2 s > 1 s'),
                                                            (diag.WARN, 'rate 3 Hz < 5 Hz')])
    assert level == diag.ERROR and message == 'stale_odom; age 2 s > 1 s; rate 3 Hz < 5 Hz'


def tracker_levels(**changes):
    t = diag.load_diagnostics_config().tracker
    values = dict(sample_time=0.1, odom_age=0.03, odom_rate=20.0, path_age=5.0,
                  period_mean=0.1, period_max=0.11, compute_max=0.002, tracking_error=0.02)
    values.update(changes)
    return diag.tracker_checks(t, **values)


def test_tracker_checks():
    assert all(level == diag.OK for level, _ in tracker_levels())
    worst = lambda checks: max(level for level, _ in checks)  # noqa: E731
    assert worst(tracker_levels(odom_age=0.4)) == diag.WARN
    assert worst(tracker_levels(odom_rate=0.5)) == diag.ERROR
    none = tracker_levels(odom_age=math.inf, odom_rate=0.0)
    assert [text for level, text in none if level] == ['no odometry received']
    # the loop, relative to T0: one missed sample (2 T0) warns, 3 T0 and more is an error
    assert worst(tracker_levels(period_max=0.2)) == diag.WARN
    assert worst(tracker_levels(period_max=0.31)) == diag.ERROR
    assert worst(tracker_levels(period_mean=0.12)) == diag.WARN
    assert worst(tracker_levels(sample_time=0.05, period_mean=0.05, period_max=0.055)) == diag.OK
    assert worst(tracker_levels(compute_max=0.06)) == diag.WARN
    assert worst(tracker_levels(compute_max=0.2)) == diag.ERROR
    assert worst(tracker_levels(period_mean=math.nan, period_max=math.nan,
                                compute_max=math.nan)) == diag.OK       # not measured yet
    assert worst(tracker_levels(tracking_error=0.5)) == diag.WARN
    assert worst(tracker_levels(tracking_error=None)) == diag.OK        # not tracking
    assert worst(tracker_levels(path_age=1e6)) == diag.OK               # path_age_warn 0: off


def test_leader_checks():
    t = diag.load_diagnostics_config().leader
    assert max(level for level, _ in diag.leader_checks(t, 10.0, 0.05)) == diag.OK
    assert max(level for level, _ in diag.leader_checks(t, 3.0, 0.05)) == diag.WARN
    assert max(level for level, _ in diag.leader_checks(t, 0.0, 5.0)) == diag.ERROR
    assert diag.leader_checks(t, 0.0, math.inf) == [(diag.ERROR, 'no scan processed')]
    assert diag.state_level('LOST', t.warn_states, t.error_states) == diag.ERROR
    assert diag.state_level('OCCLUDED', t.warn_states, t.error_states) == diag.WARN
    assert diag.state_level('TRACKING', t.warn_states, t.error_states) == diag.OK


def test_status_message_names_and_formats():
    from diagnostic_msgs.msg import DiagnosticStatus
    assert diag.status_name('/tracker_node') == 'robust_tracker: tracker_node'
    assert diag.status_name('/robot_1/tracker_node') == 'robust_tracker: robot_1/tracker_node'
    status = diag.status_message('robust_tracker: x', 'hw', diag.WARN, 'm',
                                 [('a', 0.12345), ('b', math.inf), ('c', None), ('d', 'text'),
                                  ('e', 7)])
    assert isinstance(status, DiagnosticStatus) and status.level == DiagnosticStatus.WARN
    assert status.hardware_id == 'hw'
    assert [(kv.key, kv.value) for kv in status.values] == [
        ('a', '0.123'), ('b', 'inf'), ('c', 'none'), ('d', 'text'), ('e', '7')]


# ---------------------------------------------------------------------------------------------
# over DDS
# ---------------------------------------------------------------------------------------------
class DiagnosticsProbe:
    """Test-side node recording every /diagnostics status named ``name`` with its receipt time."""

    def __init__(self, context, name, node=None):
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.executors import SingleThreadedExecutor
        self.own = node is None
        self.node = node or rclpy.create_node('diagnostics_probe', context=context)
        self.executor = None
        if self.own:
            self.executor = SingleThreadedExecutor(context=context)
            self.executor.add_node(self.node)
        self.statuses = []   # (receipt time, DiagnosticStatus)

        def on_array(msg):
            self.statuses.extend((time.monotonic(), s) for s in msg.status if s.name == name)

        self.node.create_subscription(DiagnosticArray, '/diagnostics', on_array, 50)

    def spin_until(self, predicate, timeout):
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.05)
            if predicate():
                return True
        return False

    def with_state(self, key, state):
        return [s for _, s in self.statuses if value_of(s, key) == state]

    def close(self):
        if self.own:
            self.executor.remove_node(self.node)
            self.node.destroy_node()
            self.executor.shutdown()


ODOM_RATE = 25.0        # Hz, the simulator's odometry rate in this test (not its default 20 Hz)


def test_tracker_diagnostics_in_the_loop_tracking_then_goal_reached(ros_env, ros_context,
                                                                    tmp_path):
    from diagnostic_msgs.msg import DiagnosticStatus
    sample_time = load_controller(resolve_controller_file(load_tracker_settings())).sample_time
    csv = tmp_path / 'short.csv'    # 1.5 m along +x at 0.25 m/s from the simulator's start pose
    csv.write_text('t,x,y\n' + ''.join('%.1f,%.3f,0.0\n' % (0.5 * k, 0.125 * k) for k in range(13)))
    probe = DiagnosticsProbe(ros_context, 'robust_tracker: tracker_node')
    window = diag.load_diagnostics_config().window
    logs = str(tmp_path / 'logs')
    processes = [NodeProcess('pioneer_sim_node', parameters={'odom_rate': ODOM_RATE,
                                                             'publish_scan': False},
                             env=ros_env, log_dir=logs),
                 NodeProcess('tracker_node', env=ros_env, log_dir=logs)]
    try:
        # up, active, odometry flowing over a full window: then the path
        assert probe.spin_until(lambda: any(
            value_of(s, 'state') == 'waiting_for_path' and float(value_of(
                s, 'odometry rate [Hz]')) > 0.0 for _, s in probe.statuses), 30.0), \
            [p.log_tail() for p in processes]
        probe.spin_until(lambda: False, window)
        processes.append(NodeProcess('reference_publisher', parameters={
            'trajectory_file': str(csv), 'start_delay': 1.0}, env=ros_env, log_dir=logs))
        assert probe.spin_until(lambda: probe.with_state('state', 'goal_reached'), 40.0), \
            [p.log_tail() for p in processes]
        probe.spin_until(lambda: False, 1.2)      # one periodic status at the goal
    finally:
        codes = stop_all(processes)
        probe.close()
    assert set(codes.values()) == {0}, codes
    states = [value_of(s, 'state') for _, s in probe.statuses]
    assert states.index('tracking') < states.index('goal_reached'), states
    assert all(s.hardware_id == '/tracker_node' for _, s in probe.statuses)
    # autostart: configured (inactive, one status at most), then active
    lifecycle = [value_of(s, 'lifecycle') for _, s in probe.statuses]
    assert lifecycle.count('inactive') <= 1 and set(lifecycle) <= {'inactive', 'active'}, lifecycle
    tracking = probe.with_state('state', 'tracking') + probe.with_state('state', 'arriving')
    assert len(tracking) >= 3, states            # 6 s of path: a status each second
    rates = [float(value_of(s, 'odometry rate [Hz]')) for s in tracking]
    periods = [float(value_of(s, 'loop period mean [s]')) for s in tracking]
    # the simulator's rate and the controller's T0 (the median: one window of a machine stall,
    # when best-effort odometry is dropped or the timer late, does not decide); never faster
    # than published, never a period shorter than T0 by more than the timer's jitter
    assert sorted(rates)[len(rates) // 2] == pytest.approx(ODOM_RATE, rel=0.1), rates
    assert sorted(periods)[len(periods) // 2] == pytest.approx(sample_time, rel=0.05), periods
    assert max(rates) <= 1.05 * ODOM_RATE and min(periods) >= 0.95 * sample_time, (rates, periods)
    computes = sorted(float(value_of(s, 'compute time max [s]')) for s in tracking)
    assert computes[len(computes) // 2] < 0.5 * sample_time, computes
    for status in tracking:
        period = float(value_of(status, 'loop period mean [s]'))
        assert float(value_of(status, 'sample time T0 [s]')) == pytest.approx(sample_time)
        # tracking means odometry younger than odom_timeout (else the state is stale_odom)
        assert 0.0 <= float(value_of(status, 'odometry age [s]')) <= 0.5
        assert float(value_of(status, 'loop period max [s]')) >= period
        assert float(value_of(status, 'compute time max [s]')) >= \
            float(value_of(status, 'compute time mean [s]')) > 0.0
        assert float(value_of(status, 'path age [s]')) >= 0.0
        assert status.message.split(';')[0] == value_of(status, 'state')
        assert (status.level == DiagnosticStatus.OK) == (';' not in status.message)
    assert any(s.level == DiagnosticStatus.OK for s in tracking)
    # the simulator starts on the path: the tracking error stays below the warning (the status
    # of the change to tracking, sent before the first control sample, has none yet)
    errors = [float(value_of(s, 'tracking error [m]')) for s in tracking[1:]]
    assert errors and max(errors) < diag.load_diagnostics_config().tracker.tracking_error_warn
    goal = probe.with_state('state', 'goal_reached')[-1]
    assert 'goal reached' in value_of(goal, 'stop reason')
    assert value_of(goal, 'path poses') == '13'
    print('tracking: odometry %s Hz, loop period mean %s s (T0 %g s), '
          'compute max %s s, largest tracking error %.3f m' % (
              value_of(tracking[-1], 'odometry rate [Hz]'),
              value_of(tracking[-1], 'loop period mean [s]'), sample_time,
              value_of(tracking[-1], 'compute time max [s]'), max(errors)))


def test_leader_lock_state_on_diagnostics(running):
    from diagnostic_msgs.msg import DiagnosticStatus
    proc, world = running
    probe = DiagnosticsProbe(None, 'robust_tracker: leader_follower_node', node=world.node)
    probe.executor = world.executor

    assert world.spin_until(lambda: probe.with_state('lock state', 'TRACKING'), START_TIMEOUT + 8.0)
    world.spin_until(lambda: False, diag.load_diagnostics_config().window)   # a full window
    mark = time.monotonic()
    assert world.spin_until(lambda: len([t for t, _ in probe.statuses if t > mark]) >= 2, 5.0)
    (t1, first), (t2, second) = [(t, s) for t, s in probe.statuses if t > mark][:2]
    for status in (first, second):
        assert value_of(status, 'lock state') == 'TRACKING' and status.level == DiagnosticStatus.OK
        assert status.message == 'TRACKING' and value_of(status, 'following') == 'true'
        # the world's laser publishes every 0.1 s
        assert float(value_of(status, 'scans per second [Hz]')) == pytest.approx(10.0, rel=0.15)
        assert float(value_of(status, 'since last detection [s]')) < 0.25
    # the track ages with the scans' clock, as the statuses come (one each period)
    grew = float(value_of(second, 'track age [s]')) - float(value_of(first, 'track age [s]'))
    assert grew == pytest.approx(t2 - t1, abs=0.25) and grew > 0.5, (grew, t2 - t1)
    searching = probe.with_state('lock state', 'SEARCHING')
    # (WARN, or ERROR while no scan has been processed yet: 'SEARCHING; no scan processed')
    assert all(s.level == (DiagnosticStatus.WARN if s.message == 'SEARCHING' else
                           DiagnosticStatus.ERROR) and value_of(s, 'track age [s]') == 'none'
               for s in searching)
    # the leader vanishes: OCCLUDED (WARN), then LOST after lost_timeout (ERROR)
    world.leader_visible = False
    assert world.spin_until(lambda: probe.with_state('lock state', 'LOST'), LOST_TIMEOUT + 3.0)
    occluded = probe.with_state('lock state', 'OCCLUDED')
    assert occluded and all(s.level == DiagnosticStatus.WARN for s in occluded)
    lost = probe.with_state('lock state', 'LOST')[-1]
    assert lost.level == DiagnosticStatus.ERROR and value_of(lost, 'track age [s]') == 'none'
    assert proc.poll() is None
