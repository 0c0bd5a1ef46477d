"""pioneer_sim_node: simulated Pioneer 2DX robots (and optionally a leader robot) on the ROS 2 graph.

Each robot is a :class:`robust_tracker.sim.simulator.PioneerSimulator` (eq. (1) behind the onboard
velocity loop) in a :class:`robust_tracker.sim.multi_robot.MultiRobotWorld`; this node only
converts messages, holds parameters and calls the core.

By default it simulates one robot on the topics below. With ``robots: [robot_0, robot_1, ...]``
it simulates one robot per namespace, each with the topics below under its namespace
(``robot_0/odom``, ``robot_0/ground_truth``, ``robot_0/scan``, ``robot_0/cmd_vel``), child
frames ``robot_0/base_link`` and ``robot_0/laser``; the start poses are ``robot_poses`` or a
column ``robot_spacing`` apart behind the start pose. Every robot's laser sees the other robots'
footprints (``leader_file``'s Pioneer box) and the walls. The leader robot (``leader_mode``) is
one more robot of the same world, without a laser, placed relative to the first robot.

Topics (relative names, so a namespace applies to all of them):

* subscribes ``cmd_vel`` (geometry_msgs/Twist, or TwistStamped with ``use_stamped_cmd_vel``);
  NaN/inf commands are dropped with a throttled warning, so the robot keeps its last valid
  command until the simulator's ``command_timeout`` stops it;
* publishes ``odom`` (nav_msgs/Odometry: the odometry pose, with the wheel-odometry error model
  when ``odom_noise`` is true, and the actual velocity in ``base_link``) and ``ground_truth``
  (the true pose, same message) at ``odom_rate``;
* with a leader (``leader_mode`` ``trajectory`` or ``cmd_vel``, the paper's Sect. 6.1 set-up):
  publishes ``leader/odom`` (the leader's true pose, for plots and tests), subscribes
  ``leader/cmd_vel`` in ``cmd_vel`` mode;
* publishes ``scan`` (sensor_msgs/LaserScan) from a SICK LMS200-like laser on the follower
  (``config/laser.yaml``), cast against the leader's footprint and the ``walls``.

* with ``localization_offset`` [x, y, theta] (the map->odom transform of a simulated localiser,
  settable at run time: a change is a one-off relocalisation jump): publishes ``localization``
  (geometry_msgs/PoseWithCovarianceStamped, frame ``map``) at ``localization_rate``, the true pose
  in the map frame plus Gaussian noise of ``localization_noise``
  (:func:`robust_tracker.sim.localizer.localization_pose`);
* ``obstacles`` (flat [x, y, width, length, ...] boxes in the world frame, settable at run time to
  add, move or remove them): seen by every laser; a robot that would enter one is held where it
  was (:meth:`~robust_tracker.sim.multi_robot.MultiRobotWorld.step`, a throttled ``collision``
  warning).

``odom``, ``ground_truth``, ``leader/odom``, ``localization`` and ``scan`` are published best effort
(``qos_profile_sensor_data``); the ``cmd_vel`` subscriptions are best effort too, which matches
reliable and best-effort publishers alike. The "world" is the frame ``odom_frame_id``: the follower's
odometry starts there at its initial pose (and stays exact without ``odom_noise``).

The simulator is stepped at ``sim_rate`` on a fixed grid of simulated time that runs with the
node clock (``use_sim_time`` is honoured); each message is stamped with the grid time of the
state it carries. Non-trivial logic (the leader along a trajectory, the scan, parameter checks)
lives in the pure functions below, which need no ROS graph.
"""
from .shutdown import QuietImports, run
_IMPORTS = QuietImports(__name__, 'pioneer_sim_node')   # a signal during the imports below: exit 0

from dataclasses import dataclass  # noqa: E402
import math  # noqa: E402
import os  # noqa: E402

import numpy as np  # noqa: E402

from rclpy.exceptions import ParameterException  # noqa: E402
from rclpy.node import Node  # noqa: E402
from rclpy.qos import qos_profile_sensor_data  # noqa: E402
from rcl_interfaces.msg import (FloatingPointRange, IntegerRange,  # noqa: E402
                                ParameterDescriptor, SetParametersResult)
from geometry_msgs.msg import PoseWithCovarianceStamped, Twist, TwistStamped  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from sensor_msgs.msg import LaserScan  # noqa: E402

from ..config import ConfigError, config_path, load_yaml, require  # noqa: E402
from ..sim.laser import LaserConfig, load_laser_config, simulate_scan  # noqa: E402
from ..sim.robot import load_odometry_noise, load_robot_limits  # noqa: E402
from .conversions import quaternion_from_yaw, seconds_to_stamp  # noqa: E402
from ..sim.multi_robot import (MultiRobotWorld, RobotSpec, TrajectoryDriver,  # noqa: E402
                               check_namespace, lineup_poses)
from ..reference.frames import compose, relative_pose  # noqa: E402,F401 (part of this module's API)
from ..sim.localizer import localization_pose  # noqa: E402
from ..sim.obstacles import obstacle_rows  # noqa: E402
from ..sim.simulator import SimulatorError  # noqa: E402
from ..reference.trajectories import (BUILTIN_TRAJECTORIES, EXTRA_TRAJECTORIES,  # noqa: E402
                                      builtin_trajectory)
_IMPORTS.done()

NODE_NAME = 'pioneer_sim_node'
LEADER_MODES = ('none', 'trajectory', 'cmd_vel')
_TWO_PI = 2.0 * math.pi
_MAX_CATCHUP_S = 0.5      # s, longer stalls of the node are bridged by one exact step
_WARN_PERIOD_S = 2.0      # s, throttle of repeated warnings


class SimParameterError(ValueError):
    """A parameter value (or the walls file it names) of the simulator node is unusable."""


# ---------------------------------------------------------------------------------------------
# Pure helpers (no ROS graph needed)
# ---------------------------------------------------------------------------------------------
# The leader robot moving along a timed trajectory: the multi-robot world's trajectory driver.
TrajectoryLeader = TrajectoryDriver


def leader_box(leader_pose, length, width):
    """The leader's footprint as a ``laser.simulate_scan`` box row ``(cx, cy, heading, length, width)``."""
    x, y, theta = leader_pose
    return (float(x), float(y), float(theta), float(length), float(width))


def follower_scan(follower_pose, config, leader=None, walls=None, rng=None):
    """Ranges [m] the follower's laser sees from the follower's true ``follower_pose``.

    ``leader`` is a box row of :func:`leader_box` (or ``None`` when there is no visible leader),
    ``walls`` an ``(n, 4)`` array of world segments; ``rng`` a numpy Generator for the range noise
    of ``config.range_noise_std`` (``None``: exact ranges). The laser sits at ``config.mount`` on
    the robot (:meth:`LaserConfig.sensor_pose`).
    """
    boxes = () if leader is None else (leader,)
    segments = () if walls is None else walls
    return simulate_scan(config.sensor_pose(follower_pose), config, boxes=boxes, segments=segments,
                         rng=rng)


def scan_fields(config, scan_rate):
    """The scalar fields of ``sensor_msgs/LaserScan`` for ``config`` scanned at ``scan_rate`` [Hz].

    The simulated scan is taken at a single instant, so ``time_increment`` is 0 (as Gazebo's ray
    sensor reports it) and consumers need no per-beam motion correction; ``scan_time`` is the
    period between scans.
    """
    if not isinstance(config, LaserConfig):
        raise SimParameterError('config must be a LaserConfig, got %r' % (type(config).__name__,))
    scan_rate = float(scan_rate)
    if not (math.isfinite(scan_rate) and scan_rate > 0.0):
        raise SimParameterError('scan rate must be > 0 Hz, got %r' % (scan_rate,))
    return {'angle_min': float(config.angle_min), 'angle_max': float(config.angle_max),
            'angle_increment': float(config.angle_increment), 'time_increment': 0.0,
            'scan_time': 1.0 / scan_rate, 'range_min': float(config.range_min),
            'range_max': float(config.range_max)}


def parse_walls(values, what='walls'):
    """A flat list ``[x1, y1, x2, y2, ...]`` of wall segments [m] as an ``(n, 4)`` float array."""
    try:
        flat = [float(v) for v in values]
    except (TypeError, ValueError):
        raise SimParameterError('%s must be a flat list of numbers x1, y1, x2, y2, ..., got %r'
                                % (what, values)) from None
    if any(isinstance(v, (bool, str, bytes)) for v in values):
        raise SimParameterError('%s must be a flat list of numbers, got %r' % (what, list(values)))
    if len(flat) % 4:
        raise SimParameterError('%s needs a multiple of 4 numbers (x1, y1, x2, y2 per segment), '
                                'got %d' % (what, len(flat)))
    if not all(math.isfinite(v) for v in flat):
        raise SimParameterError('%s must be finite, got %r' % (what, flat))
    return np.asarray(flat, dtype=float).reshape(-1, 4)


def load_walls_file(path):
    """Wall segments of a YAML file ``walls: [[x1, y1, x2, y2], ...]`` (world frame, m) as ``(n, 4)``."""
    try:
        data = load_yaml(path)
    except ConfigError as error:
        raise SimParameterError(str(error)) from None
    rows = data.get('walls')
    if not isinstance(rows, list) or not all(isinstance(row, list) and len(row) == 4 for row in rows):
        raise SimParameterError('%s: walls must be a list of [x1, y1, x2, y2] segments' % path)
    return parse_walls([v for row in rows for v in row], '%s: walls' % path)


def load_leader_footprint(path=None):
    """(length [m], width [m]) of the leader's footprint, section ``leader:`` of
    ``config/leader_follower.yaml`` (or ``path``)."""
    path = path or config_path('leader_follower.yaml')
    data = load_yaml(path)
    return (require(data, 'leader.footprint_length', path, positive=True),
            require(data, 'leader.footprint_width', path, positive=True))


def covariance_matrix(diagonal):
    """Row-major 6x6 covariance (36 floats) with ``diagonal`` = variances of (x, y, z, roll, pitch, yaw)."""
    diagonal = [float(v) for v in diagonal]
    if len(diagonal) != 6 or not all(math.isfinite(v) and v >= 0.0 for v in diagonal):
        raise SimParameterError('a covariance diagonal needs 6 finite variances >= 0, got %r'
                                % (diagonal,))
    matrix = [0.0] * 36
    for i, value in enumerate(diagonal):
        matrix[7 * i] = value
    return matrix


def finite_command(v, w):
    """True when the commanded (V, W) can be handed to the simulator (both finite)."""
    return math.isfinite(v) and math.isfinite(w)


def catch_up_steps(sim_time, target_time, dt, max_steps):
    """How to advance a fixed-step simulation from ``sim_time`` to ``target_time`` [s].

    Returns ``(bridge, steps)``: one exact step of ``bridge`` seconds (0 when none is needed)
    bridging a stall longer than ``max_steps`` steps, then ``steps`` steps of ``dt``. The state
    never runs ahead of ``target_time``.
    """
    behind = target_time - sim_time
    steps = int(math.floor(behind / dt + 1e-9)) if behind > 0.0 else 0
    if steps <= max_steps:
        return 0.0, steps
    return (steps - max_steps) * dt, max_steps


# ---------------------------------------------------------------------------------------------
# Parameters
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class ParamSpec:
    """One node parameter: default, description, range (inclusive) or choices, read-only flag."""

    name: str
    default: object
    description: str
    low: float = None
    high: float = None
    choices: tuple = None
    read_only: bool = True
    numeric_list: int = 0      # > 0: a list of numbers whose length must be a multiple of this
    string_list: bool = False  # a list of strings (may be empty)

    def descriptor(self):
        """The rcl_interfaces/ParameterDescriptor of this parameter."""
        desc = ParameterDescriptor(description=self.description, read_only=self.read_only)
        if self.choices:
            desc.additional_constraints = 'one of: ' + ', '.join(self.choices)
        if self.string_list:
            desc.dynamic_typing = True   # an empty list from YAML has no element type
            desc.additional_constraints = 'list of robot namespaces (letters, digits, _), unique'
        if self.numeric_list:
            desc.dynamic_typing = True   # an empty list or integers from YAML must be accepted
            desc.additional_constraints = 'flat list of numbers, a multiple of %d long' % self.numeric_list
        if self.low is not None:
            if isinstance(self.default, bool):
                pass
            elif isinstance(self.default, int):
                desc.integer_range = [IntegerRange(from_value=int(self.low), to_value=int(self.high), step=1)]
            else:
                desc.floating_point_range = [FloatingPointRange(from_value=float(self.low),
                                                                to_value=float(self.high), step=0.0)]
        return desc


_DIAG_POSE = [1e-3, 1e-3, 1e6, 1e6, 1e6, 1e-3]
_DIAG_TWIST = [1e-3, 1e-3, 1e6, 1e6, 1e6, 1e-3]

PARAMETERS = (
    # follower
    ParamSpec('robot_file', '', 'robot YAML with robot: and odometry_noise: sections; '
              "'' = the packaged config/pioneer2dx.yaml"),
    ParamSpec('initial_x', 0.0, 'follower start x [m] in the world (odom) frame', -1000.0, 1000.0),
    ParamSpec('initial_y', 0.0, 'follower start y [m] in the world (odom) frame', -1000.0, 1000.0),
    ParamSpec('initial_theta', 0.0, 'follower start heading [rad]', -_TWO_PI, _TWO_PI),
    ParamSpec('start_at_trajectory', '', "if a built-in trajectory name: start at its initial pose "
              "instead of initial_x/y/theta; '' = use initial_x/y/theta",
              choices=('',) + BUILTIN_TRAJECTORIES + EXTRA_TRAJECTORIES),
    ParamSpec('robots', [], 'namespaces of the simulated robots, e.g. [robot_0, robot_1]: each gets '
              '<ns>/odom, <ns>/ground_truth, <ns>/scan and <ns>/cmd_vel; [] = one robot on odom, '
              'ground_truth, scan, cmd_vel', string_list=True),
    ParamSpec('robot_poses', [], 'start poses of the robots, flat [x, y, theta, ...] [m, m, rad] in '
              'the world frame, one triple per robot; [] = a column robot_spacing apart behind the '
              'start pose (initial_x/y/theta or start_at_trajectory)', numeric_list=3),
    ParamSpec('robot_spacing', 1.0, 'distance between robots lined up behind the start pose [m] '
              '(robots without robot_poses)', 0.01, 100.0),
    ParamSpec('odom_noise', False, 'apply the wheel-odometry error model of robot_file to odom'),
    ParamSpec('seed', -1, 'seed of the odometry and range noise; -1 = nondeterministic', -1, 2 ** 31 - 1),
    ParamSpec('use_stamped_cmd_vel', False, 'subscribe cmd_vel as TwistStamped instead of Twist'),
    ParamSpec('sim_rate', 100.0, 'integration steps per second [Hz]', 1.0, 1000.0, read_only=False),
    ParamSpec('odom_rate', 20.0, 'odom, ground_truth and leader/odom publication rate [Hz]',
              0.1, 200.0, read_only=False),
    ParamSpec('odom_frame_id', 'odom', 'header.frame_id of odom, ground_truth, leader/odom (world frame)'),
    ParamSpec('base_frame_id', 'base_link', 'child_frame_id of odom and ground_truth'),
    ParamSpec('pose_covariance_diagonal', list(_DIAG_POSE), 'variances of odom pose (x, y, z, roll, '
              'pitch, yaw) [m^2, rad^2]', read_only=False, numeric_list=6),
    ParamSpec('twist_covariance_diagonal', list(_DIAG_TWIST), 'variances of odom twist (vx, vy, vz, '
              'wx, wy, wz) [m^2/s^2, rad^2/s^2]', read_only=False, numeric_list=6),
    # laser
    ParamSpec('publish_scan', True, 'publish the follower laser scan on scan', read_only=False),
    ParamSpec('laser_file', '', "laser YAML (laser: section); '' = the packaged config/laser.yaml"),
    ParamSpec('scan_rate', 0.0, "scan publication rate [Hz]; 0 = the laser file's scan_rate",
              0.0, 100.0, read_only=False),
    ParamSpec('scan_noise', True, "add the laser file's Gaussian range noise to the scan", read_only=False),
    ParamSpec('laser_frame_id', 'laser', 'header.frame_id of scan'),
    ParamSpec('walls', [], 'wall segments in the world frame, flat [x1, y1, x2, y2, ...] [m]',
              read_only=False, numeric_list=4),
    ParamSpec('walls_file', '', "YAML with walls: [[x1, y1, x2, y2], ...] added to walls; '' = none",
              read_only=False),
    # leader
    ParamSpec('leader_mode', 'none', 'none | trajectory (along leader_trajectory) | cmd_vel '
              '(driven by leader/cmd_vel)', choices=LEADER_MODES),
    ParamSpec('leader_trajectory', 'abrupt', 'built-in trajectory the leader drives in trajectory mode',
              choices=BUILTIN_TRAJECTORIES + EXTRA_TRAJECTORIES),
    ParamSpec('leader_start_delay', 0.0, 'seconds the leader waits before driving its trajectory [s]',
              0.0, 3600.0),
    ParamSpec('leader_initial_x', 1.5, "leader start x [m] in the follower's initial frame (ahead)",
              -100.0, 100.0),
    ParamSpec('leader_initial_y', 0.0, "leader start y [m] in the follower's initial frame (left)",
              -100.0, 100.0),
    ParamSpec('leader_initial_theta', 0.0, "leader start heading [rad] relative to the follower's",
              -_TWO_PI, _TWO_PI),
    ParamSpec('leader_file', '', "YAML with the leader footprint (leader: footprint_length, "
              "footprint_width); '' = the packaged config/leader_follower.yaml"),
    ParamSpec('leader_visible', True, 'false removes the leader from the scan (leader lost)',
              read_only=False),
    ParamSpec('leader_frame_id', 'leader/base_link', 'child_frame_id of leader/odom'),
    # navigation (docs/navigation.md)
    ParamSpec('obstacles', [], 'boxes in the world (odom) frame, flat [x, y, width, length, ...] '
              '[m] (centre, extent along x, extent along y): seen by the lasers, hit by the robots; '
              'set at run time to add, move or remove them', read_only=False, numeric_list=4),
    ParamSpec('localization_offset', [], 'the map->odom transform [x, y, theta] [m, m, rad] of a '
              'simulated localiser publishing localization (PoseWithCovarianceStamped, frame map); '
              '[] = none; a change at run time is a one-off relocalisation jump',
              read_only=False, numeric_list=3),
    ParamSpec('localization_noise', [0.02, 0.02, 0.01], 'standard deviations of the localization '
              'pose (x, y, theta) [m, m, rad]', read_only=False, numeric_list=3),
    ParamSpec('localization_rate', 10.0, 'localization publication rate [Hz]', 0.1, 100.0,
              read_only=False),
)
PARAMETER_SPECS = {spec.name: spec for spec in PARAMETERS}
_FRAME_PARAMETERS = ('odom_frame_id', 'base_frame_id', 'laser_frame_id', 'leader_frame_id')
_NAVIGATION_PARAMETERS = ('obstacles', 'localization_offset', 'localization_noise')
MAP_FRAME = 'map'   # header.frame_id of localization


def navigation_problem(name, value):
    """Why ``value`` is not acceptable for ``obstacles``, ``localization_offset`` or
    ``localization_noise``, or ``None`` if it is."""
    if isinstance(value, (str, bytes)) or not hasattr(value, '__len__') or any(
            isinstance(v, (bool, str, bytes)) for v in value):
        return '%s must be a list of numbers, got %r' % (name, value)
    if name == 'obstacles':
        try:
            obstacle_rows(value)
        except SimulatorError as error:
            return str(error)
        return None
    try:
        flat = [float(v) for v in value]
    except (TypeError, ValueError):
        return '%s must be a list of numbers, got %r' % (name, value)
    if name == 'localization_offset' and len(flat) not in (0, 3):
        return 'localization_offset must be [] or [x, y, theta], got %r' % (flat,)
    if name == 'localization_noise' and len(flat) != 3:
        return 'localization_noise must be [sigma_x, sigma_y, sigma_theta], got %r' % (flat,)
    if not all(math.isfinite(v) for v in flat):
        return '%s must be finite, got %r' % (name, flat)
    if name == 'localization_noise' and min(flat) < 0.0:
        return 'localization_noise must be >= 0, got %r' % (flat,)
    return None


def check_parameter(name, value):
    """Why ``value`` is not acceptable for parameter ``name`` (a string), or ``None`` if it is."""
    spec = PARAMETER_SPECS.get(name)
    if spec is None:
        return None     # e.g. use_sim_time: checked by rclpy
    if name in _NAVIGATION_PARAMETERS:
        return navigation_problem(name, value)
    default = spec.default
    if spec.string_list:
        return robots_problem(value)
    if spec.numeric_list == 3:
        return robot_poses_problem(value)
    if spec.numeric_list:
        if isinstance(value, (str, bytes)) or not hasattr(value, '__len__'):
            return '%s must be a list of numbers, got %r' % (name, value)
        try:
            if spec.numeric_list == 4:
                parse_walls(value, name)
            else:
                covariance_matrix(value)
        except SimParameterError as error:
            message = str(error)
            return message if message.startswith(name) else '%s: %s' % (name, message)
        return None
    if isinstance(default, bool):
        return None if isinstance(value, bool) else '%s must be true or false, got %r' % (name, value)
    if isinstance(default, float) or isinstance(default, int):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            return '%s must be a number, got %r' % (name, value)
        if not math.isfinite(value):
            return '%s must be finite, got %r' % (name, value)
        if spec.low is not None and not spec.low <= value <= spec.high:
            return '%s must be in [%g, %g], got %r' % (name, spec.low, spec.high, value)
        return None
    if not isinstance(value, str):
        return '%s must be a string, got %r' % (name, value)
    if spec.choices is not None and value not in spec.choices:
        return '%s must be one of %s, got %r' % (
            name, ', '.join(repr(c) for c in spec.choices), value)
    if name in _FRAME_PARAMETERS and not value.strip():
        return '%s must not be empty' % name
    if name == 'walls_file' and value:
        try:
            load_walls_file(value)
        except SimParameterError as error:
            return 'walls_file: %s' % error
    for key in ('robot_file', 'laser_file', 'leader_file'):
        if name == key and value and not os.path.isfile(value):
            return '%s: no such file %r' % (name, value)
    return None


MAX_ROBOTS = 100   # robots one simulator node may hold


def robots_problem(value):
    """Why ``value`` is not a usable ``robots`` list (namespaces), or ``None`` if it is."""
    if isinstance(value, (str, bytes)) or not hasattr(value, '__len__'):
        return 'robots must be a list of namespaces, got %r' % (value,)
    names = list(value)
    if len(names) > MAX_ROBOTS:
        return 'robots: at most %d robots, got %d' % (MAX_ROBOTS, len(names))
    for name in names:
        reason = check_namespace(name)
        if reason is not None:
            return 'robots: %s' % reason
        if name == 'leader':
            return "robots: 'leader' is the namespace of the leader robot (leader_mode)"
    if len(set(names)) != len(names):
        return 'robots: namespaces must be unique, got %r' % (names,)
    return None


def robot_poses_problem(value):
    """Why ``value`` is not a usable flat ``robot_poses`` list, or ``None`` if it is."""
    if isinstance(value, (str, bytes)) or not hasattr(value, '__len__'):
        return 'robot_poses must be a list of numbers, got %r' % (value,)
    if any(isinstance(v, (bool, str, bytes)) for v in value):
        return 'robot_poses must be a flat list of numbers x, y, theta, ..., got %r' % (list(value),)
    try:
        flat = [float(v) for v in value]
    except (TypeError, ValueError):
        return 'robot_poses must be a flat list of numbers x, y, theta, ..., got %r' % (value,)
    if len(flat) % 3:
        return 'robot_poses needs a multiple of 3 numbers (x, y, theta per robot), got %d' % len(flat)
    if not all(math.isfinite(v) and abs(v) <= 1000.0 for v in flat):
        return 'robot_poses must be finite numbers within +-1000, got %r' % (flat,)
    return None


def robot_start_poses(names, flat_poses, start, spacing):
    """World start pose of each robot of ``names``: the triples of ``flat_poses`` (one per robot),
    or, when it is empty, a column ``spacing`` metres apart behind ``start``
    (:func:`~robust_tracker.sim.multi_robot.lineup_poses`)."""
    flat = [float(v) for v in flat_poses]
    if not flat:
        return lineup_poses(start, len(names), spacing)
    if len(flat) != 3 * len(names):
        raise SimParameterError('robot_poses holds %d poses for %d robots (%s); give one x, y, theta '
                                'per robot or none' % (len(flat) // 3, len(names), ', '.join(names)))
    return [tuple(flat[3 * i:3 * i + 3]) for i in range(len(names))]


def default_parameters():
    """{name: default} of every node parameter (what ``config/pioneer_sim_node.yaml`` mirrors)."""
    return {spec.name: spec.default for spec in PARAMETERS}


# ---------------------------------------------------------------------------------------------
# Node
# ---------------------------------------------------------------------------------------------
class _Robot:
    """The ROS side of one simulated robot: its world index, frames and publishers."""

    __slots__ = ('index', 'name', 'base_frame', 'laser_frame', 'odom_pub', 'truth_pub', 'scan_pub',
                 'localization_pub')

    def __init__(self, index, name, base_frame, laser_frame):
        self.index = index
        self.name = name
        self.base_frame = base_frame
        self.laser_frame = laser_frame
        self.odom_pub = self.truth_pub = self.scan_pub = self.localization_pub = None


def _topic(namespace, name):
    """Relative topic ``name`` under the robot ``namespace`` ('' = the node's own namespace)."""
    return '%s/%s' % (namespace, name) if namespace else name


class PioneerSimNode(Node):
    """Simulated robots (and a leader): cmd_vel in; odom, ground_truth, scan, leader/odom out."""

    def __init__(self, **kwargs):
        super().__init__(NODE_NAME, **kwargs)
        self.add_on_set_parameters_callback(self._validate_parameters)
        for spec in PARAMETERS:
            self.declare_parameter(spec.name, spec.default, spec.descriptor())
        p = {spec.name: self.get_parameter(spec.name).value for spec in PARAMETERS}

        robot_file = p['robot_file'] or None
        limits = load_robot_limits(robot_file)
        noise = load_odometry_noise(robot_file) if p['odom_noise'] else None
        if p['start_at_trajectory']:
            start = builtin_trajectory(p['start_at_trajectory']).initial_pose()
        else:
            start = (p['initial_x'], p['initial_y'], p['initial_theta'])
        seed = p['seed']
        seeds = (None, None, None) if seed < 0 else (seed, seed + 1, seed + 2)
        self._laser = load_laser_config(p['laser_file'] or None)
        self._laser_rng = np.random.default_rng(seeds[1])
        footprint = load_leader_footprint(p['leader_file'] or None)   # every robot is a Pioneer

        names = list(p['robots']) or ['']
        poses = robot_start_poses(names, p['robot_poses'], start, p['robot_spacing'])
        specs = [RobotSpec(name, pose, footprint, laser=True,
                           seed=(None if seed < 0 else (seed if i == 0 else seed + 2 + i)),
                           odom_noise=noise)
                 for i, (name, pose) in enumerate(zip(names, poses))]
        self._leader_mode = p['leader_mode']
        self._leader = None      # world index of the leader robot
        if self._leader_mode != 'none':
            leader_start = compose(poses[0], (p['leader_initial_x'], p['leader_initial_y'],
                                              p['leader_initial_theta']))
            driver = (TrajectoryDriver(builtin_trajectory(p['leader_trajectory']), leader_start,
                                       p['leader_start_delay'])
                      if self._leader_mode == 'trajectory' else None)
            self._leader = len(specs)
            specs.append(RobotSpec('leader', leader_start, footprint, laser=False, driver=driver,
                                   seed=seeds[2]))
        self._odom_frame = p['odom_frame_id']
        self._stamped = p['use_stamped_cmd_vel']
        self._apply_dynamic(p)
        self._localization_rng = np.random.default_rng(None if seed < 0 else [seed, 1])
        self._world = MultiRobotWorld(specs, limits, self._laser, self._walls, self._obstacles)
        self._collisions = 0

        qos = qos_profile_sensor_data
        cmd_type = TwistStamped if self._stamped else Twist
        self._robots = []
        for i, name in enumerate(names):
            prefix = name + '/' if name else ''
            robot = _Robot(i, name, prefix + p['base_frame_id'], prefix + p['laser_frame_id'])
            robot.odom_pub = self.create_publisher(Odometry, _topic(name, 'odom'), qos)
            robot.truth_pub = self.create_publisher(Odometry, _topic(name, 'ground_truth'), qos)
            robot.scan_pub = self.create_publisher(LaserScan, _topic(name, 'scan'), qos)
            # created once a localization_offset is set (also at run time)
            robot.localization_pub = None
            self.create_subscription(cmd_type, _topic(name, 'cmd_vel'), self._command_callback(
                i, _topic(name, 'cmd_vel')), qos)
            self._robots.append(robot)
        self._leader_pub = None
        if self._leader is not None:
            self._leader_frame = p['leader_frame_id']
            self._leader_pub = self.create_publisher(Odometry, 'leader/odom', qos)
            if self._leader_mode == 'cmd_vel':
                self.create_subscription(cmd_type, 'leader/cmd_vel',
                                         self._command_callback(self._leader, 'leader/cmd_vel'), qos)

        self._t0 = None   # node clock [s] at simulated time 0, set by the first valid clock reading
        self._advance()
        self._sim_timer = self.create_timer(self._dt, self._advance)
        self._odom_timer = self.create_timer(1.0 / self._odom_rate, self._publish_odometry)
        self._scan_timer = self.create_timer(1.0 / self._scan_rate, self._publish_scan)
        self._localization_timer = self.create_timer(1.0 / self._localization_rate,
                                                     self._publish_localization)
        self.add_post_set_parameters_callback(self._on_parameters_set)
        where = ', '.join('%s(%.3f, %.3f, %.3f)' % ((name + ' ') if name else '', *pose)
                          for name, pose in zip(names, poses))
        self.get_logger().info(
            'simulating %s %sfrom %s at %g Hz, odom %g Hz, scan %g Hz, leader: %s%s'
            % (limits.name, '' if len(names) == 1 else 'x %d ' % len(names), where,
               1.0 / self._dt, self._odom_rate, self._scan_rate, self._leader_mode,
               ' (%s)' % p['leader_trajectory'] if self._leader_mode == 'trajectory' else ''))

    # -- parameters ----------------------------------------------------------------------------
    def _validate_parameters(self, parameters):
        for parameter in parameters:
            reason = check_parameter(parameter.name, parameter.value)
            if reason is not None:
                return SetParametersResult(successful=False, reason=reason)
        return SetParametersResult(successful=True)

    def _apply_dynamic(self, p):
        self._dt = 1.0 / p['sim_rate']
        self._max_steps = max(1, int(_MAX_CATCHUP_S / self._dt))
        self._odom_rate = p['odom_rate']
        self._scan_rate = p['scan_rate'] or self._laser.scan_rate
        self._pose_cov = covariance_matrix(p['pose_covariance_diagonal'])
        self._twist_cov = covariance_matrix(p['twist_covariance_diagonal'])
        self._publish_scan_enabled = p['publish_scan']
        self._scan_noise = p['scan_noise']
        walls = [parse_walls(p['walls'])]
        if p['walls_file']:
            walls.append(load_walls_file(p['walls_file']))
        self._walls = np.concatenate(walls, axis=0)
        if getattr(self, '_world', None) is not None:
            self._world.walls = self._walls
        self._leader_visible = p['leader_visible']
        self._obstacles = obstacle_rows(p['obstacles'])
        if getattr(self, '_world', None) is not None:
            self._world.set_obstacles(self._obstacles)
        offset = [float(v) for v in p['localization_offset']]
        self._localization_offset = tuple(offset) if offset else None
        self._localization_noise = [float(v) for v in p['localization_noise']]
        self._localization_rate = p['localization_rate']

    def _on_parameters_set(self, parameters):
        p = {spec.name: self.get_parameter(spec.name).value for spec in PARAMETERS}
        self._apply_dynamic(p)
        self._sim_timer.timer_period_ns = int(round(self._dt * 1e9))
        self._odom_timer.timer_period_ns = int(round(1e9 / self._odom_rate))
        self._scan_timer.timer_period_ns = int(round(1e9 / self._scan_rate))
        self._localization_timer.timer_period_ns = int(round(1e9 / self._localization_rate))
        self.get_logger().info('parameters updated: %s' % ', '.join(
            '%s=%r' % (param.name, param.value) for param in parameters))

    # -- simulation ----------------------------------------------------------------------------
    def _clock_seconds(self):
        return self.get_clock().now().nanoseconds * 1e-9

    def _advance(self):
        """Step the simulation on the fixed grid up to the node clock; False before the clock
        has started (``use_sim_time`` without ``/clock`` yet reads 0)."""
        now = self._clock_seconds()
        world = self._world
        if self._t0 is None:
            if now <= 0.0:
                return False
            self._t0 = now
        elif now - self._t0 < world.time - 1.0:
            # the clock jumped back (a replayed /clock restarted): keep simulating from here
            self.get_logger().warning('clock jumped back by %.2f s; simulation time continues'
                                      % (self._t0 + world.time - now),
                                      throttle_duration_sec=_WARN_PERIOD_S)
            self._t0 = now - world.time
        bridge, steps = catch_up_steps(world.time, now - self._t0, self._dt, self._max_steps)
        if bridge > 0.0:
            self.get_logger().warning('simulation fell %.2f s behind the clock; bridged in one step'
                                      % bridge, throttle_duration_sec=_WARN_PERIOD_S)
            world.step(bridge)
        for _ in range(steps):
            world.step(self._dt)
        if steps and self._obstacles.shape[0]:
            self._report_collisions()
        return True

    def _twist_of(self, msg):
        twist = msg.twist if self._stamped else msg
        return twist.linear.x, twist.angular.z

    def _command_callback(self, index, topic):
        def on_cmd_vel(msg):
            v, w = self._twist_of(msg)
            if not finite_command(v, w):
                self.get_logger().warning('ignoring non-finite %s (linear.x=%r, angular.z=%r); the '
                                          'last valid command still times out' % (topic, v, w),
                                          throttle_duration_sec=_WARN_PERIOD_S)
                return
            if self._advance():
                self._world.command(index, v, w)   # receipt time: the onboard watchdog counts arrivals
        return on_cmd_vel

    # -- output --------------------------------------------------------------------------------
    def _odometry(self, stamp, child, pose, velocity, covariance=True):
        msg = Odometry()
        msg.header.stamp = stamp
        msg.header.frame_id = self._odom_frame
        msg.child_frame_id = child
        msg.pose.pose.position.x = float(pose[0])
        msg.pose.pose.position.y = float(pose[1])
        msg.pose.pose.orientation = quaternion_from_yaw(pose[2])
        msg.twist.twist.linear.x = float(velocity[0])
        msg.twist.twist.angular.z = float(velocity[1])
        if covariance:
            msg.pose.covariance = self._pose_cov
            msg.twist.covariance = self._twist_cov
        return msg

    def _publish_odometry(self):
        if not self._advance():
            return
        world = self._world
        stamp = seconds_to_stamp(self._t0 + world.time)
        for robot in self._robots:
            state = world.state(robot.index)
            velocity = state[3:]
            robot.odom_pub.publish(self._odometry(stamp, robot.base_frame,
                                                  world.odom_pose(robot.index), velocity))
            robot.truth_pub.publish(self._odometry(stamp, robot.base_frame, state[:3], velocity,
                                                   covariance=False))
        if self._leader is not None:
            leader = world.state(self._leader)
            self._leader_pub.publish(self._odometry(stamp, self._leader_frame, leader[:3], leader[3:],
                                                    covariance=False))

    def _publish_scan(self):
        if not self._publish_scan_enabled or not self._advance():
            return
        hidden = (self._leader,) if self._leader is not None and not self._leader_visible else ()
        scans = self._world.scan(self._laser_rng if self._scan_noise else None, hidden=hidden)
        stamp = seconds_to_stamp(self._t0 + self._world.time)
        fields = scan_fields(self._laser, self._scan_rate)
        for robot, ranges in zip(self._robots, scans):
            msg = LaserScan(**fields)
            msg.header.stamp = stamp
            msg.header.frame_id = robot.laser_frame
            msg.ranges = ranges.astype(np.float32).tolist()
            robot.scan_pub.publish(msg)


    def _publish_localization(self):
        """Each robot's pose in the map frame as a localiser would give it (with
        ``localization_offset`` set): the map->odom transform composed with the true pose, plus
        ``localization_noise``; the covariance holds the noise's variances."""
        if self._localization_offset is None or not self._advance():
            return
        world = self._world
        stamp = seconds_to_stamp(self._t0 + world.time)
        sx, sy, sth = self._localization_noise
        covariance = covariance_matrix([sx * sx, sy * sy, 1e6, 1e6, 1e6, sth * sth])
        for robot in self._robots:
            if robot.localization_pub is None:
                robot.localization_pub = self.create_publisher(
                    PoseWithCovarianceStamped, _topic(robot.name, 'localization'),
                    qos_profile_sensor_data)
            x, y, theta = localization_pose(world.state(robot.index)[:3],
                                            self._localization_offset, self._localization_noise,
                                            self._localization_rng)
            msg = PoseWithCovarianceStamped()
            msg.header.stamp = stamp
            msg.header.frame_id = MAP_FRAME
            msg.pose.pose.position.x = float(x)
            msg.pose.pose.position.y = float(y)
            msg.pose.pose.orientation = quaternion_from_yaw(theta)
            msg.pose.covariance = covariance
            robot.localization_pub.publish(msg)

    def _report_collisions(self):
        """One warning (throttled) while a robot pushes against an obstacle."""
        total = sum(self._world.collisions)
        if total > self._collisions:
            self._collisions = total
            self.get_logger().warning('collision: a robot hit an obstacle (%d blocked steps so '
                                      'far)' % total, throttle_duration_sec=_WARN_PERIOD_S)


def main(args=None):
    """Entry point (``ros2 run robust_tracker pioneer_sim_node``): an unusable parameter is one
    ``cannot start`` line and exit code 1; SIGINT/SIGTERM at any point exit code 0
    (:mod:`.shutdown`)."""
    # ConfigError, SimulatorError, TrajectoryError, SimParameterError, rejected parameter
    return run(PioneerSimNode, NODE_NAME, args, startup_errors=(ValueError, ParameterException))


if __name__ == '__main__':
    raise SystemExit(main())
