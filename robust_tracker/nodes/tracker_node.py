"""ROS 2 node running the robust H-infinity path tracker (seed paper §5-6, Fig. 9) on a robot.

Topics
  ``odom``  (sub, nav_msgs/Odometry, sensor-data QoS): the measured pose (x_n, y_n, theta_n).
  ``path``  (sub, nav_msgs/Path, reliable + transient-local, depth 1): the reference. Strictly
            increasing pose stamps make it timed (t = stamps), equal or zero stamps an untimed
            geometric path (see :func:`robust_tracker.nodes.conversions.path_to_trajectory`).
            An empty path stops the robot.
  ``cmd_vel`` (pub, geometry_msgs/Twist, or TwistStamped with ``use_stamped_cmd_vel``; reliable):
            (V, W) every controller sample T0 while tracking, zero in every other state.
  ``tracking_error`` (pub, geometry_msgs/Vector3Stamped, frame = the path's): x = position error
            [m] to the current reference point (timed: the reference at the path's clock, the
            node's time less what the safety stop held it back; untimed: the tracker's
            virtual-time reference; the goal while turning to its heading), y = signed cross-track error [m] to the path
            (positive: robot left of the path), z = heading error [rad] (reference - robot).
  ``/diagnostics`` (pub, diagnostic_msgs/DiagnosticArray; absolute, as diagnostic_updater): one
            status "robust_tracker: <namespace/>tracker_node" every ``period`` of
            config/diagnostics.yaml (1 s) and on every state change: lifecycle and control state
            (waiting_for_path = idle, tracking, arriving, goal_reached, the stops with their reason),
            odometry age and rate, path age, control-loop period (mean, max) and compute time per
            cycle over the statistics window, the last tracking errors; OK / WARN / ERROR by the
            thresholds of that file (:mod:`robust_tracker.nodes.diagnostics`); with the navigation
            features also the localisation (age, used, refused and why, the map->odom
            correction and what is left to absorb of it), the stretch between cusps and whether
            it is driven backwards, the safety stop (speed scale, why, scan age). States
            turning (to the goal heading), slowed and safety_stop (WARN, with the reason),
            waiting_for_localization (WARN).
  ``localization_topic`` (sub, geometry_msgs/PoseWithCovarianceStamped or nav_msgs/Odometry by
            ``localization_type``, sensor-data QoS; with ``localization_topic`` set): a localiser's
            pose of the robot in the map frame; with the odometry at its stamp (interpolated) it
            gives the map->odom correction (:class:`robust_tracker.control.localization.MapOdomCorrection`):
            a path in that frame is tracked through it, a relocalisation absorbed at a bounded
            rate; a stale, non-finite or out-of-order localisation is refused with the reason.
  ``safety_scan_topic`` (sub, sensor_msgs/LaserScan, sensor-data QoS; when set): the safety
            stop (:mod:`robust_tracker.control.safety`): the speed scaled down for returns in the
            footprint swept along the plan, zero within ``stop_distance``; a scan older than the
            navigation file's scan_timeout stops the robot.

Paths as a navigation stack plans them (:class:`robust_tracker.control.navigation.NavigationTracker`):
a stretch whose pose headings oppose its direction of travel is driven backwards, cusps
included, timed or untimed; with ``goal_heading_tolerance`` the robot turns on the spot to the
final heading before the goal is declared (docs/navigation.md).

Lifecycle (a managed node, rclpy.lifecycle; services /tracker_node/change_state, get_state, ...):
  unconfigured -> ``configure`` (loads and checks the files: an unusable one is FAILURE with one
  error line, the node stays unconfigured) -> inactive (subscribed, nothing on cmd_vel) ->
  ``activate`` -> active (cmd_vel every T0) -> ``deactivate`` (one zero command, then nothing) ->
  inactive -> ``cleanup`` -> unconfigured; ``shutdown`` from any state (zero first when active),
  also on SIGINT/SIGTERM. ``autostart`` (default true) configures and activates at startup, and
  configures again after a parameter change when that first configure failed, so ``ros2 run``
  alone tracks; ``autostart:=false`` waits for a lifecycle manager or ``ros2 lifecycle set``.

Parameters (declared with descriptions and ranges; see config/tracker_node.yaml):
  ``controller_file``, ``robot_file``, ``tracker_file`` (paths, default the packaged
  tracker.yaml's controller, pioneer2dx.yaml, tracker.yaml; an unusable file makes configure fail,
  an unusable file set at run time is rejected with the reason, in every lifecycle state; a
  controller whose sampled loop with the robot file's plant is unstable or lacks the gain margin
  of config/controller_limits.yaml counts as unusable: ``design.loop.check_controller_loop``),
  ``feedforward`` ('preview', 'lag', 'none'; '' = the tracker_file's), ``odom_timeout`` (s, 0.01-10), ``use_stamped_cmd_vel`` (bool,
  read-only), ``cmd_vel_frame_id``, ``check_frame_id`` (bool), ``frame_id`` ('' = the odometry's
  frame), ``ignore_path_stamps`` (bool), ``shutdown_ack_timeout`` (s, 0-10), ``autostart`` (bool,
  read-only), ``diagnostics_file`` ('' = config/diagnostics.yaml), ``hardware_id`` (of the
  diagnostics status, '' = the node's full name).

Timing of a timed path: the trajectory starts when the node accepts it (the first control sample
with the path and valid odometry, i.e. within T0 of its arrival when odometry is flowing). If
the first pose stamp lies in the future the start waits until that stamp (the reference holds at
the first point meanwhile); if it lies in the past (a latched path, a clock offset) the path is
shifted to start now from its first point rather than jumping into the middle, unless it replaces
a path under way and its stamps span now (a rolling reference such as ``leader_reference``, which
is then followed by its stamps: :func:`path_start_time`).

Nothing is published on cmd_vel unless the node is active. Active, the robot is stopped (zero
command) before a path and odometry have arrived, on stale odometry (``odom_timeout``), on non-finite odometry, after a rejected
path (NaN, bad stamps, wrong frame), on an empty path, at the goal, and on shutdown (SIGINT or
SIGTERM: the zero is published and acknowledged before the context goes down; on deactivate
likewise).

Only message conversion, parameters and state changes live here; the control law is
:class:`robust_tracker.control.hinf.HinfTracker`, eqs. (54)-(55), run along the path's stretches by
:class:`robust_tracker.control.navigation.NavigationTracker` with its
:class:`~robust_tracker.control.navigation.NavigationInputs`.
"""
from .shutdown import QuietImports, run
_IMPORTS = QuietImports(__name__, 'tracker_node')   # a signal during the imports below: exit 0

import math  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402
from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from geometry_msgs.msg import PoseWithCovarianceStamped, Twist, TwistStamped, Vector3Stamped  # noqa: E402
from nav_msgs.msg import Odometry, Path  # noqa: E402
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor  # noqa: E402
from rcl_interfaces.msg import SetParametersResult  # noqa: E402
from rclpy.clock import Clock, ClockType  # noqa: E402
from rclpy.duration import Duration  # noqa: E402
from rclpy.exceptions import (InvalidParameterTypeException,  # noqa: E402
                              InvalidParameterValueException)
from rclpy.lifecycle import LifecycleNode, TransitionCallbackReturn  # noqa: E402
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402
from rclpy.qos import qos_profile_sensor_data  # noqa: E402
from rclpy.serialization import deserialize_message  # noqa: E402
from sensor_msgs.msg import LaserScan  # noqa: E402

from ..config import ConfigError, config_path  # noqa: E402
from ..control.controller_file import load_controller  # noqa: E402
from ..control.hinf import HinfTracker, load_tracker_settings, resolve_controller_file  # noqa: E402
from ..control.localization import load_localization_settings  # noqa: E402
from ..control.navigation import (NavigationInputs, NavigationTracker,  # noqa: E402
                                  load_navigation_settings)
from ..control import safety  # noqa: E402
from ..perception.segmentation import check_scan  # noqa: E402
from ..design.loop import check_controller_loop  # noqa: E402
from ..sim.robot import load_robot_limits  # noqa: E402
from .conversions import (PathArrays, odometry_problem, path_to_trajectory,  # noqa: E402
                          pose_from_odometry, pose_problem)
from .conversions import stamp_to_seconds, tracking_error_message, velocity_command  # noqa: E402
from . import diagnostics  # noqa: E402
from ..sim.simulator import arc_step  # noqa: E402
from ..control.interface import TrackingInputError  # noqa: E402
from ..reference.angles import wrap_angle  # noqa: E402
from ..reference.trajectories import TrajectoryError  # noqa: E402
_IMPORTS.done()

PATH_QOS = QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)
WATCHDOG_PERIOD = 0.5     # s (steady clock), period of the /clock check
LOCALIZATION_TYPES = {'pose': PoseWithCovarianceStamped, 'odometry': Odometry}
STOP_STATES = ('not_configured', 'configure_failed', 'waiting_for_path', 'waiting_for_odom',
               'invalid_odom', 'stale_odom', 'goal_reached', 'gave_up', 'stopped',
               'waiting_for_localization', 'safety_stop',
               'rejected_path', 'fault', 'clock_stopped', 'unconfigured', 'inactive', 'finalized')


# ---------------------------------------------------------------------------------------------
# pure decisions (no ROS): unit-tested in test/test_tracker_node.py
# ---------------------------------------------------------------------------------------------
def path_start_time(trajectory, now, replacing=False):
    """Clock time [s] at which ``trajectory``'s first point becomes the reference.

    Timed: ``max(now, t[0])`` (a future first stamp delays the start, a past one is shifted to
    now), except for a path ``replacing`` one under way whose stamps span ``now``: that is a
    rolling reference (``leader_reference``, re-published for every scan and stamped with the
    scan's time) and is followed by its stamps, ``t[0]``; shifted to now, it would lag by its
    latency (measured over DDS in the convoy: the second follower's spacing 1.163 m at most
    against 1.14 m offline). Untimed: ``now``.
    """
    if trajectory.timed:
        first, last = float(trajectory.t[0]), float(trajectory.t[-1])
        if replacing and first <= now <= last:
            return first
        return max(float(now), first)
    return float(now)


def predict_pose(pose, linear, angular, age):
    """``pose`` advanced by eq. (1) for ``age`` seconds at constant (``linear``, ``angular``)."""
    if not age > 0.0:
        return pose
    return arc_step(pose[0], pose[1], pose[2], linear * age, angular * age)


def odometry_age(now, received):
    """Seconds since the last valid odometry was received (inf if none yet)."""
    return math.inf if received is None else float(now) - float(received)


def odometry_stale(now, received, timeout):
    """True when no valid odometry arrived within ``timeout`` [s] before ``now``."""
    return not odometry_age(now, received) <= timeout


def frame_problem(path_frame, odom_frame, check, expected='', map_frame=None):
    """Why a path in ``path_frame`` cannot be tracked with odometry in ``odom_frame`` (no tf2 in
    this node: both must be the same frame, or the path in ``map_frame``, the frame of the
    localisation in use, when there is one), or None when it can. ``expected`` non-empty fixes
    the frame the odometry (and a path not in the map frame) must be in."""
    if not check:
        return None
    if map_frame and path_frame == map_frame:
        if expected and odom_frame != expected:
            return 'odometry frame %r is not the expected frame %r' % (odom_frame, expected)
        return None
    if expected:
        if path_frame != expected:
            return 'path frame %r is not the expected frame %r' % (path_frame, expected)
        if odom_frame != expected:
            return 'odometry frame %r is not the expected frame %r' % (odom_frame, expected)
        return None
    if path_frame == odom_frame:
        return None
    if map_frame:
        return ('path frame %r is neither the odometry frame %r nor the localisation frame %r'
                % (path_frame, odom_frame, map_frame))
    return ('path frame %r differs from the odometry frame %r (no tf2 here: publish the path in '
            'the odometry frame, set localization_topic to a localiser of the path\'s frame, or '
            'set check_frame_id false)' % (path_frame, odom_frame))


def control_state(configured, have_path, terminal, odom_received, odom_valid, now, timeout):
    """The node's state for this sample: 'tracking' (run the controller) or why it stops.

    Priority: 'not_configured' > a terminal path state ('goal_reached', 'gave_up', 'stopped',
    'rejected_path', 'fault') > 'waiting_for_path' > 'waiting_for_odom' > 'invalid_odom' >
    'stale_odom'.
    """
    if not configured:
        return 'not_configured'
    if terminal is not None:
        return terminal
    if not have_path:
        return 'waiting_for_path'
    if odom_received is None:
        return 'waiting_for_odom'
    if not odom_valid:
        return 'invalid_odom'
    if odometry_stale(now, odom_received, timeout):
        return 'stale_odom'
    return 'tracking'


def safety_state(scale):
    """'clear', 'slowed' or 'stopped' for the safety stop's speed scale."""
    return 'clear' if scale >= 1.0 else ('stopped' if scale <= 0.0 else 'slowed')


def cross_track_error(trajectory, x, y, hint=None):
    """(signed cross-track distance [m], arc length of the foot [m], segment index) of (x, y)
    to ``trajectory``: positive when the point lies left of the path direction."""
    arc, distance, segment, fx, fy = trajectory.project(x, y, hint=hint)
    dx = float(trajectory.x[segment + 1] - trajectory.x[segment])
    dy = float(trajectory.y[segment + 1] - trajectory.y[segment])
    side = dx * (y - fy) - dy * (x - fx)
    return (-distance if side < 0.0 else distance), arc, segment


def tracking_errors(trajectory, pose, reference, hint=None):
    """(position error [m], signed cross-track error [m], heading error [rad], segment) of the
    robot ``pose`` (x, y, theta) against the reference point ``reference`` (x, y, theta)."""
    x, y, theta = pose
    xr, yr, thr = reference
    cross, _, segment = cross_track_error(trajectory, x, y, hint)
    return math.hypot(xr - x, yr - y), cross, wrap_angle(thr - theta), segment


def same_path(a, b):
    """True when two trajectories hold the same points, times and timing (a re-delivered or
    republished path, which must not restart tracking)."""
    if a is None or b is None or a.timed != b.timed or len(a) != len(b):
        return False
    return bool((a.t == b.t).all() and (a.x == b.x).all() and (a.y == b.y).all())


def carry_motion(previous, tracker):
    """Hand the motion in force from the ``previous`` tracker to a rebuilt one (a parameter change
    while tracking), so the new one starts from the command in force and its acceleration limits
    rate-limit the change: the last command and the base's predicted velocity.

    Uses ``HinfTracker.take_over(previous)`` when the control law offers it; until then the
    last command (public) and the predicted base velocity (``_base_velocity``) are copied here.
    """
    take_over = getattr(tracker, 'take_over', None)
    if take_over is not None:
        take_over(previous)
        return
    tracker.last_command = previous.last_command
    if hasattr(previous, '_base_velocity'):
        tracker._base_velocity = previous._base_velocity


# ---------------------------------------------------------------------------------------------
# node
# ---------------------------------------------------------------------------------------------
def _descriptor(description, low=None, high=None, read_only=False):
    descriptor = ParameterDescriptor(description=description, read_only=read_only)
    if isinstance(low, int):
        descriptor.integer_range = [IntegerRange(from_value=low, to_value=high, step=1)]
    elif low is not None:
        descriptor.floating_point_range = [FloatingPointRange(from_value=low, to_value=high,
                                                              step=0.0)]
    return descriptor


# name: (default, descriptor, (low, high) for doubles)
PARAMETERS = {
    'controller_file': ('', _descriptor(
        'ROS 2 parameter file of the discrete controller K_rd and its sample time T0 '
        '(generated by design_controller); empty = the controller_file named in tracker_file, '
        'as make_hinf_tracker')),
    'robot_file': (config_path('pioneer2dx.yaml'), _descriptor(
        'robot YAML with the speed and acceleration limits the commands are saturated to')),
    'tracker_file': (config_path('tracker.yaml'), _descriptor(
        'run-time settings of the tracker (feed-forward, arrival, virtual-time speed)')),
    'feedforward': ('', _descriptor(
        "feed-forward added to the H-infinity feedback: preview (the commands the base can "
        "follow, planned over a receding horizon), lag (the reference velocities one lag "
        "ahead) or none; '' = the tracker_file's setting")),
    'odom_timeout': (0.5, _descriptor(
        'odometry older than this [s] stops the robot', 0.01, 10.0)),
    'use_stamped_cmd_vel': (False, _descriptor(
        'publish geometry_msgs/TwistStamped (Jazzy diff_drive_controller) instead of Twist; '
        'read-only, set at startup', read_only=True)),
    'cmd_vel_frame_id': ('base_link', _descriptor(
        'header.frame_id of TwistStamped commands')),
    'check_frame_id': (True, _descriptor(
        'reject paths whose frame_id differs from the odometry frame (there is no tf2 here)')),
    'frame_id': ('', _descriptor(
        "if non-empty, the frame path and odometry must both be in; '' = the odometry's frame")),
    'shutdown_ack_timeout': (0.5, _descriptor(
        'on shutdown, wait up to this long [s] for reliable subscribers to acknowledge the '
        'final zero command (Fast DDS acknowledges with its heartbeat, ~3 s)', 0.0, 10.0)),
    'ignore_path_stamps': (False, _descriptor(
        'follow every path as an untimed geometric path, whatever its pose stamps')),
    'latency_compensation': (True, _descriptor(
        'advance the odometry pose to the control instant with its own twist (eq. (1) over the '
        "odometry's age): the controller acts on where the robot is, not where it was")),
    'max_path_poses': (500000, _descriptor(
        'a path with more poses is refused before it is converted (stop, one log line)',
        2, 10000000)),
    'max_path_coordinate': (1.0e5, _descriptor(
        'a path pose farther than this [m] from the frame origin in x or y is refused', 1.0, 1.0e9)),
    'odom_quaternion_tolerance': (0.01, _descriptor(
        'odometry whose orientation quaternion norm differs from 1 by more than this is refused '
        '(zero velocity); a zero quaternion is a driver that never filled it', 1.0e-6, 0.5)),
    'autostart': (True, _descriptor(
        'configure and activate at startup (and again after a parameter change while the '
        'startup configure failed), so that ros2 run alone tracks; false: wait for a lifecycle '
        'manager (ros2 lifecycle set /tracker_node configure, activate); read-only',
        read_only=True)),
    'diagnostics_file': ('', _descriptor(
        "thresholds of the /diagnostics levels; '' = the packaged config/diagnostics.yaml")),
    'hardware_id': ('', _descriptor(
        "hardware_id of the node's /diagnostics status; '' = the node's namespace and name")),
    'localization_topic': ('', _descriptor(
        "a localiser's pose of the robot in the map frame (see localization_type): a path in that "
        "frame is then tracked through the map->odom correction it gives; '' = none (a path "
        "in another frame than the odometry's is refused); read-only", read_only=True)),
    'localization_type': ('pose', _descriptor(
        'message of localization_topic: pose (geometry_msgs/PoseWithCovarianceStamped, as AMCL '
        'publishes it) or odometry (nav_msgs/Odometry in the map frame, as a fused localiser '
        'publishes it); read-only', read_only=True)),
    'goal_heading_tolerance': (0.0, _descriptor(
        "after the last pose is reached, turn on the spot to its heading within this [rad] (and "
        "the acceleration limits); the goal is declared only then. 0 = off", 0.0, 3.1416)),
    'safety_scan_topic': ('', _descriptor(
        "sensor_msgs/LaserScan of a laser on the robot (its mount in navigation_file): speed "
        "scaled down for returns in the footprint swept along the plan, stop within "
        "stop_distance; a stale scan stops the robot. '' = off; read-only", read_only=True)),
    'slowdown_time': (2.0, _descriptor(
        'the plan swept for laser returns covers this many seconds [s] (at least the stopping '
        'distance); the speed falls so that the robot would reach the stop line in this time',
        0.1, 30.0)),
    'stop_distance': (0.2, _descriptor(
        'the robot stops with laser returns this close [m] ahead of its footprint along the plan',
        0.0, 5.0)),
    'navigation_file': ('', _descriptor(
        "settings of the localisation, cusps, goal heading and safety stop; '' = the packaged "
        "config/navigation.yaml")),
    'clock_timeout': (1.0, _descriptor(
        'with use_sim_time: /clock standing still this long [s, wall time] stops the robot with a '
        'throttled warning (the control timer runs on /clock and would just fall silent)',
        0.1, 60.0)),
}
_RANGES = {name: (d.floating_point_range[0].from_value, d.floating_point_range[0].to_value)
           for name, (_, d) in PARAMETERS.items() if d.floating_point_range}
_INT_RANGES = {name: (d.integer_range[0].from_value, d.integer_range[0].to_value)
               for name, (_, d) in PARAMETERS.items() if d.integer_range}


class TrackerNode(LifecycleNode):
    """Thin wrapper: Odometry + Path -> :class:`HinfTracker` -> cmd_vel every T0, as a managed
    (lifecycle) node.

    * unconfigured: parameters only (and /diagnostics); nothing on cmd_vel.
    * ``configure``: loads and checks the controller, robot and tracker files (an unusable one:
      FAILURE, one error line, the node stays unconfigured); creates the publishers (lifecycle
      publishers, disabled) and the odom / path subscriptions (a path arriving while inactive is
      kept and tracked once active).
    * ``activate``: starts the control timer: cmd_vel every T0 (zero while not tracking).
    * ``deactivate``: publishes one zero command (acknowledged, bounded by
      ``shutdown_ack_timeout``) and stops the timer; nothing more on cmd_vel while inactive. A
      later activate resumes the path from rest with its time origin (as after stale odometry).
    * ``cleanup``: forgets the controller, path and odometry, destroys the publishers and
      subscriptions. ``shutdown`` (also on SIGINT/SIGTERM): zero command first when active.

    With ``autostart`` (default) the node configures and activates itself at startup.
    """

    def __init__(self):
        super().__init__('tracker_node')
        self._params = {}
        for name, (default, descriptor) in PARAMETERS.items():
            self._params[name] = self._declare(name, default, descriptor)
        self._stamped = self._params['use_stamped_cmd_vel']
        self._diagnostics_config = diagnostics.load_or_packaged(self._params['diagnostics_file'], self.get_logger())
        # absolute, as diagnostic_updater: one /diagnostics for every robot (the status name
        # carries the namespace); every other topic is relative
        self._diagnostics_pub = self.create_publisher(DiagnosticArray, diagnostics.TOPIC, 10)
        self._cmd_pub = self._error_pub = None
        self._subscriptions_made = []
        self._lifecycle = 'unconfigured'
        self._configure_error = None     # why the last configure failed
        self._autostart_pending = False  # autostart's configure failed: retried on a parameter change
        self._timer = None
        self._controller = self._limits = self._settings = self._tracker = None
        self._config_error = None
        self._candidate = None
        self._clock_seen = None       # (ROS time, steady time) of the last /clock progress
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._reset_run_state()

        self.add_on_set_parameters_callback(self._validate_parameters)
        self.add_post_set_parameters_callback(self._apply_parameters)
        self.create_timer(WATCHDOG_PERIOD, self._watchdog, clock=self._steady)
        self._diagnostics_timer = self.create_timer(self._diagnostics_config.period,
                                                    self._publish_diagnostics, clock=self._steady)
        if self._params['autostart']:
            self._autostart()
        else:
            self.get_logger().info('unconfigured (autostart false): waiting for the lifecycle '
                                   'transitions configure and activate')
        self._publish_diagnostics()

    def _reset_run_state(self):
        """Forget path, odometry and the tracking state (startup and cleanup)."""
        self._state = None
        self._trajectory = None       # accepted path (Trajectory) and its frame
        self._path_frame = ''
        self._path_received = None    # node clock when the path in use arrived
        self._terminal = None         # terminal path state, see control_state()
        self._start = None            # clock time of the path's first point, once reset
        self._needs_reset = True
        self._bumpless = False
        self._hint = None
        self._pose = None
        self._odom_twist = (0.0, 0.0)
        self._odom_stamp = -math.inf
        self._odom_frame = ''
        self._odom_received = None
        self._odom_valid = True
        self._odom_problem = None
        self._fault = None            # why the last control sample was refused (non-finite)
        self._reason = None           # why the robot is stopped (the state's log line)
        self._last_path_data = None   # CDR bytes of the last path message handled
        self._errors = None           # last (position, cross-track, heading) tracking error
        self._control = None          # last pose the law saw (the path's frame)
        self._inputs = None           # odometry by stamp, map->odom correction, safety scan
        self._correction = None       # the inputs' map->odom correction (localization_topic)
        self._map_frame = None        # frame of the localisations received
        self._use_correction = False  # the path is in the map frame: tracked through it
        self._localization_problem = None   # why the last localisation was refused
        self._last_tick = None
        self._scan_problem = None     # why the last scan was refused
        self._safety = (1.0, None)    # (speed scale, reason) of the last sample
        window = self._diagnostics_config.window
        self._odom_window = diagnostics.RollingWindow(window)    # valid odometry arrivals
        self._loop_window = diagnostics.RollingWindow(window)    # control samples, compute time

    # -- lifecycle ---------------------------------------------------------------------------
    def _autostart(self):
        """configure, then activate; a failed configure is retried on a parameter change."""
        self._autostart_pending = False
        if self.trigger_configure() != TransitionCallbackReturn.SUCCESS:
            self._autostart_pending = True
            return
        self.trigger_activate()

    @property
    def lifecycle_state(self):
        """'unconfigured', 'inactive', 'active' or 'finalized'."""
        return self._lifecycle

    def on_configure(self, state):
        """Load and check the files and parameters; create publishers and subscriptions."""
        try:
            built = self._build(self._params)
        except ConfigError as error:
            self._configure_error = self._config_error = str(error)
            self.get_logger().error('configure failed: %s; the node stays unconfigured (a good '
                                    'value: ros2 param set, then configure)' % error)
            self._publish_diagnostics()
            return TransitionCallbackReturn.FAILURE
        self._configure_error = None
        self._autostart_pending = False
        self._cmd_pub = self.create_lifecycle_publisher(
            TwistStamped if self._stamped else Twist, 'cmd_vel', 10)
        self._error_pub = self.create_lifecycle_publisher(Vector3Stamped, 'tracking_error', 10)
        self._subscriptions_made = [
            self.create_subscription(Odometry, 'odom', self._on_odom, qos_profile_sensor_data),
            # raw: the path is read from its CDR bytes with numpy (PathArrays.from_cdr), so a
            # large one neither stalls the control loop nor the shutdown; an identical
            # republish is skipped
            self.create_subscription(Path, 'path', self._on_path, PATH_QOS, raw=True)]
        if self._params['localization_topic']:
            self._subscriptions_made.append(self.create_subscription(
                LOCALIZATION_TYPES[self._params['localization_type']],
                self._params['localization_topic'], self._on_localization,
                qos_profile_sensor_data))
        if self._params['safety_scan_topic']:
            self._subscriptions_made.append(self.create_subscription(
                LaserScan, self._params['safety_scan_topic'], self._on_scan,
                qos_profile_sensor_data))
        self._reset_run_state()
        self._install(built)
        self._inputs = NavigationInputs(self._localization_settings, self._safety_settings,
                                        localizing=bool(self._params['localization_topic']),
                                        scanning=bool(self._params['safety_scan_topic']))
        self._correction = self._inputs.correction
        self._lifecycle = 'inactive'
        self.get_logger().info('configured: controller %s (T0 = %g s)' % (
            self._controller_file(), self._controller.sample_time))
        self._publish_diagnostics()
        return super().on_configure(state)

    def on_activate(self, state):
        """Enable the publishers and start the control timer (cmd_vel every T0)."""
        result = super().on_activate(state)
        if result != TransitionCallbackReturn.SUCCESS:
            return result
        self._lifecycle = 'active'
        self._state = None            # the first sample reports its state
        self._needs_reset = True
        self._bumpless = False
        self._loop_window.clear()
        self._timer = self.create_timer(self._period(), self._on_timer)
        self.get_logger().info('active: commanding %s every %g s' % (
            self.resolve_topic_name('cmd_vel'), self._period()))
        self._on_timer(record=False)  # report the initial state at once
        return TransitionCallbackReturn.SUCCESS

    def on_deactivate(self, state):
        """One zero command (acknowledged, bounded), then nothing on cmd_vel."""
        self._halt('deactivate')
        self._lifecycle = 'inactive'
        self._publish_diagnostics()
        return super().on_deactivate(state)

    def on_cleanup(self, state):
        """Forget controller, path and odometry; destroy publishers and subscriptions."""
        self._release()
        self._lifecycle = 'unconfigured'
        self.get_logger().info('cleaned up: unconfigured')
        self._publish_diagnostics()
        return super().on_cleanup(state)

    def on_shutdown(self, state):
        """From any state: a zero command first if the node was commanding."""
        if self._lifecycle == 'active':
            self._halt('shutdown')
        else:
            self.get_logger().info('shutdown (%s: nothing was commanded)' % self._lifecycle)
        self._lifecycle = 'finalized'
        self._publish_diagnostics()
        return TransitionCallbackReturn.SUCCESS

    def on_error(self, state):
        """A transition raised: stop commanding, back to unconfigured."""
        self.get_logger().error('lifecycle transition failed from %s: back to unconfigured'
                                % state.label)
        if self._lifecycle == 'active':
            self._halt('error')
        self._release()
        self._lifecycle = 'unconfigured'
        return TransitionCallbackReturn.SUCCESS

    def _halt(self, why):
        """Stop the control timer and publish one zero command, acknowledged (bounded)."""
        if self._timer is not None:
            self.destroy_timer(self._timer)
            self._timer = None
        self.stop_robot(why)
        self._needs_reset = True
        self._bumpless = False

    def _release(self):
        for subscription in self._subscriptions_made:
            self.destroy_subscription(subscription)
        self._subscriptions_made = []
        for publisher in (self._cmd_pub, self._error_pub):
            if publisher is not None:
                self.destroy_lifecycle_publisher(publisher)
        self._cmd_pub = self._error_pub = None
        self._controller = self._limits = self._settings = self._tracker = None
        self._reset_run_state()

    def _controller_file(self):
        return resolve_controller_file(self._settings, self._params['controller_file']) \
            if self._settings is not None else self._params['controller_file']

    # -- parameters --------------------------------------------------------------------------
    def _declare(self, name, default, descriptor):
        """Declare a parameter; an override of the wrong type or out of range is reported and
        the default used instead (the node never fails to start over a parameter value)."""
        try:
            return self.declare_parameter(name, default, descriptor).value
        except (InvalidParameterTypeException, InvalidParameterValueException) as error:
            self.get_logger().error('parameter %s: %s; using the default %r' % (name, error, default))
            return self.declare_parameter(name, default, descriptor, ignore_override=True).value

    def _build(self, params):
        """(controller, limits, settings) from parameter values; raises ConfigError (with the
        file and the reason) when one of the files is unusable, or when the controller's
        sampled loop with the robot file's plant is not stable with the margin of
        config/controller_limits.yaml (:func:`robust_tracker.design.loop.check_controller_loop`)."""
        if params['localization_type'] not in LOCALIZATION_TYPES:
            raise ConfigError('localization_type must be one of %s, got %r' % (
                ', '.join(LOCALIZATION_TYPES), params['localization_type']))
        overrides = {'feedforward': params['feedforward']} if params['feedforward'] else {}
        settings = load_tracker_settings(params['tracker_file'], **overrides)
        controller_file = resolve_controller_file(settings, params['controller_file'])
        controller = load_controller(controller_file)
        limits = load_robot_limits(params['robot_file'])
        check_controller_loop(controller, limits.velocity_time_constant, limits.command_delay,
                              controller_file)
        navigation_file = params['navigation_file'] or None
        navigation = (load_navigation_settings(navigation_file),
                      load_localization_settings(navigation_file),
                      safety.load_safety_settings(navigation_file))
        try:
            tracker = NavigationTracker(HinfTracker(controller, limits, settings), navigation[0],
                                        params['goal_heading_tolerance'])
        except (ValueError, ArithmeticError, np.linalg.LinAlgError) as error:
            raise ConfigError('%s: controller unusable (%s)' % (controller_file, error)) from None
        return controller, limits, settings, tracker, navigation

    def _install(self, built):
        previous = self._tracker
        self._controller, self._limits, self._settings, self._tracker, navigation = built
        _, self._localization_settings, self._safety_settings = navigation
        if self._inputs is not None:
            self._inputs.safety = self._safety_settings
        if self._correction is not None:
            self._correction.settings = self._localization_settings
        self._config_error = None
        self._needs_reset = True
        # a new configuration while tracking continues from the command in force (the
        # acceleration limits then rate-limit the change, as every other command change)
        self._bumpless = previous is not None and self._state == 'tracking'
        if self._bumpless:
            carry_motion(previous, self._tracker)
        if self._terminal == 'fault':
            self._terminal = None   # the new configuration gets its chance
        if self._timer is not None and self._timer.timer_period_ns != int(self._period() * 1e9):
            self._timer.timer_period_ns = int(self._period() * 1e9)

    def _period(self):
        """The control period: the loaded controller's T0 [s]."""
        return self._controller.sample_time

    def _validate_parameters(self, parameters):
        """Reject out-of-range values and unusable files with the reason (the old values stay)."""
        params = dict(self._params)
        for parameter in parameters:
            if parameter.name not in PARAMETERS:
                continue
            value = parameter.value
            if parameter.name in _RANGES:
                low, high = _RANGES[parameter.name]
                if not (isinstance(value, float) and math.isfinite(value) and low <= value <= high):
                    return SetParametersResult(successful=False, reason='%s must be a finite '
                                               'number in [%g, %g], got %r' % (
                                                   parameter.name, low, high, value))
            if parameter.name in _INT_RANGES:
                low, high = _INT_RANGES[parameter.name]
                if not (isinstance(value, int) and low <= value <= high):
                    return SetParametersResult(successful=False, reason='%s must be an integer '
                                               'in [%d, %d], got %r' % (
                                                   parameter.name, low, high, value))
            if parameter.name == 'localization_type' and value not in LOCALIZATION_TYPES:
                return SetParametersResult(successful=False, reason='localization_type must be '
                                           'one of %s, got %r' % (', '.join(LOCALIZATION_TYPES),
                                                                  value))
            params[parameter.name] = value
        names = {p.name for p in parameters}
        self._candidate = None
        if 'diagnostics_file' in names:
            try:
                diagnostics.load_diagnostics_config(params['diagnostics_file'] or None)
            except ConfigError as error:
                return SetParametersResult(successful=False, reason=str(error))
        if names & {'controller_file', 'robot_file', 'tracker_file', 'feedforward',
                    'navigation_file', 'goal_heading_tolerance'}:
            try:
                self._candidate = self._build(params)
            except ConfigError as error:
                return SetParametersResult(successful=False, reason=str(error))
        return SetParametersResult(successful=True)

    def _apply_parameters(self, parameters):
        names = {p.name for p in parameters}
        for parameter in parameters:
            if parameter.name in PARAMETERS:
                self._params[parameter.name] = parameter.value
        self._last_path_data = None   # the next path (even an identical one) is read anew
        if 'diagnostics_file' in names:
            self._diagnostics_config = diagnostics.load_or_packaged(self._params['diagnostics_file'], self.get_logger())
            self._diagnostics_timer.timer_period_ns = int(self._diagnostics_config.period * 1e9)
        candidate, self._candidate = self._candidate, None
        if self._lifecycle in ('inactive', 'active'):
            if candidate is not None:
                self._install(candidate)
                self.get_logger().info('configuration reloaded (controller %s, T0 = %g s)' % (
                    self._params['controller_file'], self._controller.sample_time))
        elif self._lifecycle == 'unconfigured' and self._autostart_pending and names & set(PARAMETERS):
            self.get_logger().info('autostart: parameters changed, configuring again')
            self._autostart()

    # -- subscriptions -----------------------------------------------------------------------
    def _now(self):
        return self.get_clock().now().nanoseconds * 1e-9

    def _on_odom(self, msg):
        problem = odometry_problem(msg, self._params['odom_quaternion_tolerance'])
        if problem is not None:
            if self._odom_valid:
                self._publish_zero()   # do not wait for the next sample
                self._odom_problem = problem
            self._odom_valid = False
            return
        if not self._odom_valid or self._state in ('stale_odom', 'invalid_odom'):
            # resuming after a stop: restart the controller from rest, same time origin
            self._needs_reset = True
            self._bumpless = False
        self._odom_valid = True
        self._pose = pose_from_odometry(msg)
        self._odom_twist = (msg.twist.twist.linear.x, msg.twist.twist.angular.z)
        self._odom_stamp = stamp_to_seconds(msg.header.stamp)
        self._odom_frame = msg.header.frame_id
        self._odom_received = self._now()
        self._odom_window.add(self._odom_received)
        problem = self._inputs.add_odometry(self._odom_stamp, self._pose)
        if problem is not None:
            self._refuse_localization(problem)

    def _on_localization(self, msg):
        """A localiser's map pose: the map->odom correction from it and the odometry at its
        stamp (:class:`MapOdomCorrection`); an unusable one is refused with the reason."""
        if self._correction is None:
            return
        problem = pose_problem(msg.pose.pose, self._params['odom_quaternion_tolerance'])
        if problem is None and not msg.header.frame_id:
            problem = 'no frame_id'
        if problem is None and self._map_frame and msg.header.frame_id != self._map_frame:
            problem = 'frame %r, the localisation so far was in %r' % (msg.header.frame_id,
                                                                        self._map_frame)
        if problem is None:
            problem = self._correction.add_localization(
                stamp_to_seconds(msg.header.stamp), pose_from_odometry(msg), self._now())
        if problem is not None:
            self._refuse_localization(problem)
            return
        self._map_frame = msg.header.frame_id

    def _refuse_localization(self, problem):
        self._localization_problem = problem
        self.get_logger().warning('localisation on %s not used: %s' % (
            self._params['localization_topic'], problem), throttle_duration_sec=2.0)

    def _on_scan(self, msg):
        """The safety laser's scan: its returns as points in the laser frame, with its stamp."""
        try:
            ranges, angle_min, increment, range_min, range_max = check_scan(
                msg.ranges, msg.angle_min, msg.angle_increment, msg.range_min, msg.range_max)
        except ValueError as error:
            self._scan_problem = str(error)
            self.get_logger().warning('scan on %s not used: %s' % (
                self._params['safety_scan_topic'], error), throttle_duration_sec=2.0)
            return
        problem = self._inputs.add_scan(stamp_to_seconds(msg.header.stamp), safety.scan_points(
            ranges, angle_min, increment, range_min, range_max))
        if problem is not None:
            self._scan_problem = problem

    def _on_path(self, data):
        """A path's CDR bytes: an identical republish costs one comparison; otherwise the poses
        are read with numpy (``max_path_poses`` checked before) and converted, bounded
        (``max_path_coordinate``) and checked as :func:`path_to_trajectory` says."""
        if data == self._last_path_data:
            return   # re-delivery (republish) of the message just handled: changes nothing
        self._last_path_data = data
        try:
            arrays = PathArrays.from_cdr(data, self._params['max_path_poses'])
            if arrays is None:   # pose frame_ids of different lengths: the ordinary way
                try:
                    message = deserialize_message(data, Path)
                except Exception as error:  # noqa: BLE001 - rmw's own message for bad data
                    raise TrajectoryError('path: unreadable message (%s)' % error) from None
                arrays = PathArrays.from_message(message)
            if not len(arrays):
                self._set_path(None, '', 'stopped', 'empty path received: stopping')
                return
            trajectory = path_to_trajectory(arrays, ignore_stamps=self._params['ignore_path_stamps'],
                                            max_coordinate=self._params['max_path_coordinate'])
        except ValueError as error:   # TrajectoryError: NaN, bad stamps, too large, degenerate
            self.get_logger().warning('rejected path: %s' % error, throttle_duration_sec=2.0)
            self._set_path(None, '', 'rejected_path', None, 'rejected path: %s' % error)
            return
        if same_path(trajectory, self._trajectory) and arrays.frame_id == self._path_frame:
            return   # the same path again (other bytes, e.g. a new header stamp): no restart
        self._set_path(trajectory, arrays.frame_id, None, None)

    def _set_path(self, trajectory, frame, terminal, text, reason=None):
        # a path replacing the one being tracked switches bumplessly (K_rd state and the last
        # command carried over); after any stop the tracker starts from rest
        # (_bumpless stays set when a second path arrives before the first replacement took)
        self._bumpless = terminal is None and (self._state == 'tracking' or self._bumpless)
        self._trajectory = trajectory
        self._path_frame = frame
        self._path_received = self._now() if trajectory is not None else None
        self._errors = None
        if reason is not None:
            self._reason = reason
        self._terminal = terminal
        self._start = None
        self._needs_reset = True
        self._hint = None
        if terminal is not None:
            self._publish_zero()
            self._enter(terminal, text, force=True, reason=reason)
        elif not self._bumpless:
            self._state = None   # a new path after a stop: report the next state; a bumpless
            #                      replacement (e.g. every scan while following) stays quiet

    # -- control -----------------------------------------------------------------------------
    def _on_timer(self, record=True):
        """One control sample; ``record``: count it in the loop statistics of /diagnostics
        (not the extra sample at activation, which is off the timer's grid)."""
        started = time.perf_counter()
        try:
            self._tick()
        except Exception as error:  # noqa: BLE001 - a robot must not keep its last command
            self._needs_reset = True
            self.get_logger().error('control sample failed (%s: %s): zero velocity' % (
                type(error).__name__, error), throttle_duration_sec=5.0)
            self._publish_zero()
        if record:
            self._loop_window.add(self._now(), time.perf_counter() - started)

    def _tick(self):
        now = self._now()
        state = control_state(self._tracker is not None, self._trajectory is not None,
                              self._terminal, self._odom_received, self._odom_valid, now,
                              self._params['odom_timeout'])
        if self._correction is not None and self._last_tick is not None and self._pose:
            self._inputs.advance(now - self._last_tick, self._pose, self._tracker)
        self._last_tick = now
        if state == 'tracking':
            localised = self._correction is not None and self._correction.available
            if (self._correction is not None and not localised
                    and self._path_frame != self._odom_frame):
                state = 'waiting_for_localization'
            problem = None if state != 'tracking' else frame_problem(
                self._path_frame, self._odom_frame, self._params['check_frame_id'],
                self._params['frame_id'], self._map_frame if localised else None)
            self._use_correction = localised and self._path_frame == self._map_frame \
                and self._path_frame != self._odom_frame
            if problem is not None:
                self.get_logger().warning('rejected path: %s' % problem,
                                          throttle_duration_sec=2.0)
                self._set_path(None, '', 'rejected_path', None, 'rejected path: %s' % problem)
                return
        if state != 'tracking':
            self._publish_zero()
            self._enter(state)
            return
        try:
            v, w = self._step(now)
        except (TrackingInputError, TrajectoryError, ValueError, ArithmeticError) as error:
            # a non-finite command or state never reaches cmd_vel: zero, one line, 'fault'
            # latched until a new path or configuration: a persistent fault does not flap
            self._publish_zero()
            self._fault = str(error)
            self._terminal = 'fault'
            self._enter('fault')
            self._needs_reset = True
            self._bumpless = False
            return
        if self._tracker.goal_reached:
            self._terminal = 'goal_reached'
            self._enter('goal_reached')
        elif self._tracker.mode == 'stopped':
            self._terminal = 'gave_up'
            self._enter('gave_up')
        self._publish(v, w)

    def _control_pose(self, now):
        """The odometry pose, advanced to ``now`` when latency compensation is on (an odometry
        stamp from the future or older than odom_timeout is not extrapolated)."""
        if not self._params['latency_compensation']:
            return self._pose
        age = now - self._odom_stamp
        if not 0.0 < age <= self._params['odom_timeout']:
            return self._pose
        return predict_pose(self._pose, self._odom_twist[0], self._odom_twist[1], age)

    def _step(self, now):
        tracker, trajectory = self._tracker, self._trajectory
        pose = self._control_pose(now)
        pose = self._inputs.control_pose(pose, self._use_correction, self._tracker)
        self._control = pose
        if self._needs_reset:
            if self._start is None:
                self._start = path_start_time(trajectory, now, replacing=self._bumpless)
            # keeps the time origin (start - t[0]) of a path already under way
            tracker.reset(trajectory, pose, self._start, keep_state=self._bumpless)
            self._needs_reset = self._bumpless = False
            self._hint = None
            self._enter('tracking')
        if not all(math.isfinite(value) for value in pose):
            raise ValueError('the control pose is not finite: %r' % (pose,))
        self._update_safety(now, pose)
        v, w = tracker.step(now, pose, self._safety[0])
        if not (math.isfinite(v) and math.isfinite(w)):
            raise ValueError('controller produced a non-finite command (%r, %r)' % (v, w))
        limits = self._limits
        if abs(v) > limits.max_linear_velocity or abs(w) > limits.max_angular_velocity:
            raise ValueError('controller produced a command beyond the limits (%r, %r)' % (v, w))
        # timed: the reference at the path's clock (the node's, held back while the safety stop
        # slowed the robot); untimed: the virtual-time reference; the goal while turning to it
        xr, yr, thr = tracker.reference_pose(now)
        position, cross, heading, self._hint = tracking_errors(
            trajectory, pose, (xr, yr, thr), self._hint)
        self._errors = (position, cross, heading)
        self._error_pub.publish(tracking_error_message(
            self.get_clock().now().to_msg(), self._path_frame, position, cross, heading))
        return v, w

    def _update_safety(self, now, pose):
        """The safety stop's (speed scale, reason) for this sample (:mod:`..control.safety`):
        the returns of the newest scan, placed by the odometry at its stamp (and the map->odom
        correction for a map-frame path), in the footprint swept along the plan; a scan older
        than scan_timeout (or none) stops the robot. Changes are logged and reported."""
        if not self._params['safety_scan_topic']:
            return
        result = self._inputs.speed_scale(
            self._tracker, pose, now, self._use_correction, self._params['slowdown_time'],
            self._params['stop_distance'], self._limits,
            self.resolve_topic_name(self._params['safety_scan_topic']))
        previous, self._safety = self._safety, result
        if safety_state(previous[0]) != safety_state(result[0]):
            if result[1] is None:
                self.get_logger().info('safety: clear, full speed again')
            else:
                self.get_logger().warning('safety: %s' % result[1])
            self._publish_diagnostics()

    # -- output ------------------------------------------------------------------------------
    def _publish(self, v, w):
        """(v, w) on cmd_vel; nothing unless the node is active (a lifecycle node commands only
        then)."""
        if self._lifecycle != 'active' or self._cmd_pub is None:
            return
        stamp = self.get_clock().now().to_msg() if self._stamped else None
        self._cmd_pub.publish(velocity_command(v, w, self._stamped, stamp,
                                               self._params['cmd_vel_frame_id']))

    def _publish_zero(self):
        self._publish(0.0, 0.0)

    def _watchdog(self):
        """Every WATCHDOG_PERIOD of the steady clock, while active: a /clock that stopped under
        use_sim_time stops the robot with a throttled warning (the control timer, on /clock,
        falls silent)."""
        if self._lifecycle != 'active' or not self.get_parameter('use_sim_time').value:
            return
        now, steady = self._now(), self._steady.now().nanoseconds * 1e-9
        if self._clock_seen is None or now != self._clock_seen[0]:
            self._clock_seen = (now, steady)
            if self._state == 'clock_stopped':
                self._state = None   # the next sample reports its state
        elif steady - self._clock_seen[1] > self._params['clock_timeout']:
            self._publish_zero()
            self._needs_reset = True
            self._bumpless = False
            if self._state != 'clock_stopped':
                self._reason = '/clock has not advanced for %.1f s' % (steady - self._clock_seen[1])
                self._state = 'clock_stopped'
                self._publish_diagnostics()
            self.get_logger().warning(
                'use_sim_time: /clock has not advanced for %.1f s (stuck at %.3f s): zero '
                'velocity until it runs again' % (steady - self._clock_seen[1], now),
                throttle_duration_sec=5.0)

    def diagnostic_state(self):
        """The state /diagnostics reports: the lifecycle state unless active ('unconfigured',
        'configure_failed', 'inactive', 'finalized'), else the control state ('tracking' becomes
        'arriving' once the reference has ended and the tracker steers to the goal)."""
        if self._lifecycle == 'unconfigured':
            return 'configure_failed' if self._configure_error else 'unconfigured'
        if self._lifecycle != 'active':
            return self._lifecycle
        state = self._state or 'starting'
        tracker = self._tracker
        if state == 'tracking' and tracker is not None:
            if self._params['safety_scan_topic'] and safety_state(self._safety[0]) != 'clear':
                return 'safety_stop' if self._safety[0] <= 0.0 else 'slowed'
            if tracker.turning:
                return 'turning'
            if tracker.mode == 'arriving':
                return 'arriving'
        return state

    def diagnostic_status(self):
        """The node's diagnostic_msgs/DiagnosticStatus now (see robust_tracker.nodes.diagnostics)."""
        config = self._diagnostics_config
        thresholds = config.tracker
        now = self._now()
        state = self.diagnostic_state()
        level = diagnostics.state_level(state, thresholds.warn_states, thresholds.error_states)
        odom_age = odometry_age(now, self._odom_received)
        odom_rate = self._odom_window.rate(now)
        period_mean, period_max = self._loop_window.intervals(now)
        compute_mean, compute_max = self._loop_window.values(now)
        path_age = None if self._path_received is None else now - self._path_received
        sample_time = self._controller.sample_time if self._controller is not None else None
        moving = state in ('tracking', 'arriving', 'turning', 'slowed')
        errors = self._errors if moving else None
        checks = []
        if self._lifecycle == 'active':
            checks = diagnostics.tracker_checks(
                thresholds, sample_time, odom_age, odom_rate, path_age, period_mean, period_max,
                compute_max, errors[0] if errors is not None else None)
        checks += self._navigation_checks(now)
        level, message = diagnostics.summary(state, level, checks)
        values = [('lifecycle', self._lifecycle), ('state', state)]
        if state in STOP_STATES:
            values.append(('stop reason', self._stop_reason(state)))
        values += [
            ('controller', self._controller_file() or 'none'),
            ('sample time T0 [s]', sample_time),
            ('odometry age [s]', odom_age),
            ('odometry rate [Hz]', odom_rate),
            ('path age [s]', path_age),
            ('path poses', len(self._trajectory) if self._trajectory is not None else 0),
            ('loop period mean [s]', period_mean),
            ('loop period max [s]', period_max),
            ('compute time mean [s]', compute_mean),
            ('compute time max [s]', compute_max),
            ('tracking error [m]', self._errors[0] if self._errors else None),
            ('cross-track error [m]', self._errors[1] if self._errors else None),
            ('heading error [rad]', self._errors[2] if self._errors else None),
            ('statistics window [s]', config.window)]
        values += self._navigation_values(now)
        return diagnostics.status_message(
            diagnostics.status_name(self.get_fully_qualified_name()),
            self._params['hardware_id'] or self.get_fully_qualified_name(), level, message,
            values, digits=4)

    def _navigation_values(self, now):
        """The /diagnostics values of the localisation, the cusps and the safety stop (only
        those switched on)."""
        values = []
        tracker = self._tracker
        if tracker is not None and tracker.trajectory is not None:
            stretch, stretches = tracker.stretches
            values += [('path stretches', stretches), ('stretch', stretch),
                       ('driving backwards', 'yes' if tracker.reversing else 'no')]
        correction = self._correction
        if correction is not None:
            applied = correction.applied or (math.nan,) * 3
            to_absorb = correction.offset(self._pose) if self._pose else (0.0, 0.0)
            values += [('localization topic', self.resolve_topic_name(
                self._params['localization_topic'])),
                ('localization frame', self._map_frame or 'none yet'),
                ('localization age [s]', correction.age(now)),
                ('localizations used', correction.accepted),
                ('localizations refused', correction.refused),
                ('localizations skipped before the first odometry', correction.skipped),
                ('relocalisations', correction.jumps),
                ('last localization refused', self._localization_problem or 'none'),
                ('map->odom x [m]', applied[0]), ('map->odom y [m]', applied[1]),
                ('map->odom theta [rad]', applied[2]),
                ('correction to absorb [m]', to_absorb[0]),
                ('correction to absorb [rad]', to_absorb[1]),
                ('path tracked through the correction', 'yes' if self._use_correction else 'no')]
        if self._params['safety_scan_topic']:
            scan = self._inputs.scan if self._inputs is not None else None
            scan_age = math.inf if scan is None else now - scan[0]
            values += [('safety speed scale', self._safety[0]),
                       ('safety', self._safety[1] or 'clear'),
                       ('scan age [s]', scan_age),
                       ('last scan refused', self._scan_problem or 'none')]
        return values

    def _navigation_checks(self, now):
        """WARN while the localisation in use is older than its timeout (the correction holds
        its last value) and while the safety stop slows or stops the robot (with its reason)."""
        checks = []
        if self._lifecycle != 'active':
            return checks
        correction = self._correction
        if correction is not None and correction.available:
            checks.append(diagnostics.above('localization age', correction.age(now),
                                            correction.settings.timeout, math.inf, 's', 2))
        if self._params['safety_scan_topic'] and self._safety[1] is not None:
            checks.append((diagnostics.WARN, 'safety: %s' % self._safety[1]))
        return checks

    def _stop_reason(self, state):
        if state == 'safety_stop':
            return self._safety[1]
        if state == 'configure_failed':
            return self._configure_error
        if state == 'unconfigured':
            return 'not configured yet (autostart false: waiting for configure)'
        if state == 'inactive':
            return 'inactive: not commanding (waiting for activate)'
        if state == 'finalized':
            return 'shut down'
        if state == 'starting':
            return 'starting'
        return self._reason or self._describe(state) or state

    def _publish_diagnostics(self):
        """One DiagnosticArray on /diagnostics (every diagnostics period and on state changes)."""
        msg = DiagnosticArray(status=[self.diagnostic_status()])
        msg.header.stamp = self.get_clock().now().to_msg()
        self._diagnostics_pub.publish(msg)

    def stop_robot(self, why='shutdown'):
        """Publish a zero command (only while active) and wait (at most
        ``shutdown_ack_timeout``) until reliable subscribers acknowledge it. The publisher is
        synchronous (rmw_fastrtps default): the sample is on the wire when publish() returns; the
        wait covers a retransmission."""
        if self._lifecycle != 'active' or self._cmd_pub is None:
            return
        self._publish_zero()
        timeout = self._params['shutdown_ack_timeout']
        acked = self._cmd_pub.wait_for_all_acked(Duration(nanoseconds=int(timeout * 1e9)))
        self.get_logger().info('%s: zero velocity published%s' % (
            why, '' if acked else ' (not yet acknowledged after %g s)' % timeout))

    def shut_down(self):
        """SIGINT/SIGTERM (:func:`.shutdown.run`'s stop hook): the lifecycle shutdown transition
        (a zero command first when active); a transition that cannot run still stops the robot."""
        if self._lifecycle == 'finalized':
            return
        try:
            self.trigger_shutdown()
        except Exception as error:  # noqa: BLE001 - the zero must go out whatever failed
            self.get_logger().error('shutdown transition failed (%s)' % error)
        if self._lifecycle != 'finalized':
            self.stop_robot()

    def _enter(self, state, text=None, force=False, reason=None):
        """Log one line when the state changes (quiet in steady state)."""
        if state == self._state and not force:
            return
        self._state = state
        if text is None:
            text = self._describe(state)
        self._reason = reason if reason is not None else text
        self._publish_diagnostics()
        if text is None:
            return
        # one call site per severity: rclpy refuses a severity change at the same call site
        if state in ('not_configured', 'fault'):
            self.get_logger().error(text)
        elif state in ('stale_odom', 'invalid_odom', 'gave_up', 'rejected_path'):
            self.get_logger().warning(text)
        else:
            self.get_logger().info(text)

    def _describe(self, state):
        if state == 'not_configured':
            return ('configuration unusable: %s; publishing zero velocity until a parameter '
                    'change fixes it' % self._config_error)
        if state == 'waiting_for_path':
            return 'waiting for a path on %s' % self.resolve_topic_name('path')
        if state == 'waiting_for_odom':
            return 'waiting for odometry on %s' % self.resolve_topic_name('odom')
        if state == 'waiting_for_localization':
            return ('waiting for a localisation on %s to track the path in frame %r (the '
                    'odometry is in %r)%s' % (
                        self.resolve_topic_name(self._params['localization_topic']),
                        self._path_frame, self._odom_frame,
                        '; last refused: %s' % self._localization_problem
                        if self._localization_problem else ''))
        if state == 'invalid_odom':
            return 'odometry refused (%s): zero velocity until a valid pose arrives' % (
                self._odom_problem)
        if state == 'fault':
            return ('control sample refused (%s): zero velocity until a new path or '
                    'configuration' % self._fault)
        if state == 'stale_odom':
            return 'odometry stale (none for more than odom_timeout = %g s): zero velocity' % (
                self._params['odom_timeout'])
        if state == 'tracking':
            trajectory = self._trajectory
            if trajectory.timed:
                delay = self._start - self._now()
                return 'tracking timed path: %d poses, %.1f s, %.2f m in frame %r%s' % (
                    len(trajectory), trajectory.duration, trajectory.length, self._path_frame,
                    ' (starts in %.1f s)' % delay if delay > 0.05 else '')
            return 'tracking untimed path: %d poses, %.2f m in frame %r' % (
                len(trajectory), trajectory.length, self._path_frame)
        if state == 'goal_reached':
            x, y, heading = self._trajectory.final_pose()
            robot = self._control or self._pose
            return 'goal reached: (%.3f, %.3f), robot %.3f m from it, heading %+.3f rad off' % (
                x, y, math.hypot(x - robot[0], y - robot[1]), wrap_angle(robot[2] - heading))
        if state == 'gave_up':
            return 'reference ended and the goal was not reached within goal_timeout: stopped'
        return None


def main(args=None):
    """``ros2 run robust_tracker tracker_node``: SIGINT/SIGTERM at any point end it with exit code
    0, the zero command published (and acknowledged) last (:mod:`.shutdown`)."""
    return run(TrackerNode, 'tracker_node', args, stop=TrackerNode.shut_down,
               on_error=TrackerNode._publish_zero)


if __name__ == '__main__':
    sys.exit(main())
