"""ROS 2 node laying a rigid formation on one timed path: one timed nav_msgs/Path per robot.

The seed paper's future work (Sect. 7): the formation's trajectory and each robot's relative
position are given; each robot tracks its own slot with its own ``tracker_node``. The core is
:mod:`robust_tracker.reference.formation` (slot k at p(t) + R(theta(t)) offset_k, heading along
its own velocity, checked against the robot's limits); this node converts messages, holds the
parameters and publishes.

Parameters (defaults in ``config/formation_node.yaml``)
  ``formation`` (string, 'diamond_1m'), ``formation_file`` (string, '' = config/formations.yaml):
      the slots (name, along, left [m]) and the feasibility settings.
  ``robot_namespaces`` (string array, [''] = the slot names): the namespace of each slot's robot,
      in the formation's order; slot k's path goes to ``<namespace_k>/path``.
  ``trajectory`` (string, ''): a built-in formation path; '' = wait for a timed path on
      ``formation/path``. ``trajectory_file`` (string, ''): a ``t,x,y[,theta]`` CSV instead.
      ``trajectories_file`` (string, '' = config/trajectories.yaml): the built-ins' numbers
      (config/formation_trajectories.yaml holds formation-scale ones).
  ``robot_file`` (string, '' = config/pioneer2dx.yaml): the limits each slot is checked against.
  ``frame_id`` (string, 'odom'): frame of the slot paths of a built-in/CSV path (a path from the
      topic keeps its own frame). ``start_delay`` (double [s], 2.0): publication to the first slot
      point of a built-in/CSV path (a path from the topic keeps its own stamps).
  ``wait_for_robots`` (double [s], 10.0): a built-in/CSV path is stamped and published once every
      slot topic has a subscriber (or after this long, with a warning): tracker_node shifts a
      timed path that reaches it after its first stamp to start on arrival, so a robot whose
      tracker is discovered late would lag its slot by the delay. 0 = publish at once.
  ``republish_period`` (double [s], 0 = once): republish the same slot paths this often.
  ``on_infeasible`` ('refuse_formation' | 'refuse_slot'): a slot path its robot cannot follow
      within its limits is never published nor altered; every violation is one error line (slot,
      quantity, where, when, value and limit). ``refuse_formation`` (default) then publishes no
      slot path at all (the robots keep what they had); ``refuse_slot`` publishes the feasible
      slots.

Topics: subscribes ``formation/path`` (nav_msgs/Path, reliable + transient-local; a timed path
replaces the current one, an empty path stops every robot: an empty path goes to each slot);
publishes ``<namespace_k>/path`` (nav_msgs/Path, reliable + transient-local, depth 1, as
reference_publisher: a tracker that starts later still gets it). Every parameter change is
validated (a refused one gets the reason) and then re-plans. A bad parameter at start is one
error line and exit code 1.
"""
from .shutdown import QuietImports, run
_IMPORTS = QuietImports(__name__, 'formation_node')   # a signal during the imports below: exit 0

from dataclasses import dataclass  # noqa: E402
import re  # noqa: E402
import sys  # noqa: E402

from nav_msgs.msg import Path  # noqa: E402
from rcl_interfaces.msg import (FloatingPointRange, ParameterDescriptor,  # noqa: E402
                                SetParametersResult)
from rclpy.exceptions import ParameterException  # noqa: E402
from rclpy.node import Node  # noqa: E402

from ..config import ConfigError  # noqa: E402
from ..reference.formation import (FormationError, load_formation, load_slot_limits,  # noqa: E402
                                   plan_formation)
from ..reference.trajectories import BUILTIN_TRAJECTORIES, builtin_trajectory, load_csv  # noqa: E402
from ..sim.robot import load_robot_limits  # noqa: E402
from .conversions import path_to_trajectory, trajectory_to_path  # noqa: E402
from .reference_publisher import PATH_QOS  # noqa: E402
_IMPORTS.done()

NODE_NAME = 'formation_node'
POLICIES = ('refuse_formation', 'refuse_slot')
INPUT_TOPIC = 'formation/path'
SLOT_TOPIC = 'path'
WAIT_POLL_PERIOD = 0.05    # s, how often the subscriber count is looked at before publishing
_NAMESPACE = re.compile(r'^/?[A-Za-z][A-Za-z0-9_]*(/[A-Za-z][A-Za-z0-9_]*)*$')


def _range(low, high):
    return [FloatingPointRange(from_value=low, to_value=high, step=0.0)]


PARAMETERS = {
    'formation': ('diamond_1m', ParameterDescriptor(
        description='formation of formation_file (slots: name, along [m], left [m])')),
    'formation_file': ('', ParameterDescriptor(
        description="YAML of formations and feasibility settings; '' = config/formations.yaml")),
    'robot_namespaces': ([''], ParameterDescriptor(
        description="namespace of each slot's robot in the formation's order; [''] = the slot "
                    "names")),
    'trajectory': ('', ParameterDescriptor(
        description="built-in formation path (%s); '' = wait for a timed path on %s"
                    % (', '.join(BUILTIN_TRAJECTORIES), INPUT_TOPIC))),
    'trajectory_file': ('', ParameterDescriptor(
        description="t,x,y[,theta] CSV formation path (overrides trajectory); '' = none")),
    'trajectories_file': ('', ParameterDescriptor(
        description="YAML of the built-in trajectories; '' = config/trajectories.yaml")),
    'robot_file': ('', ParameterDescriptor(
        description="robot limits every slot is checked against; '' = config/pioneer2dx.yaml")),
    'frame_id': ('odom', ParameterDescriptor(
        description='frame of the slot paths of a built-in/CSV path (the trackers\' odometry frame)')),
    'start_delay': (2.0, ParameterDescriptor(
        description='seconds from publication to the first slot point (built-in/CSV path)',
        floating_point_range=_range(0.0, 3600.0))),
    'wait_for_robots': (10.0, ParameterDescriptor(
        description='seconds to wait for a subscriber on every slot topic before stamping and '
                    'publishing a built-in/CSV path (0 = publish at once)',
        floating_point_range=_range(0.0, 3600.0))),
    'republish_period': (0.0, ParameterDescriptor(
        description='republish the slot paths every this many seconds (0 = once)',
        floating_point_range=_range(0.0, 3600.0))),
    'on_infeasible': ('refuse_formation', ParameterDescriptor(
        description='refuse_formation: publish no slot path when any slot is infeasible; '
                    'refuse_slot: publish the feasible slots only')),
}


@dataclass(frozen=True)
class Setup:
    """What a parameter set means: the formation, one namespace per slot, the slot limits, the
    built-in/CSV formation path (None: from the topic) and the publishing settings."""

    formation: object
    namespaces: tuple
    limits: object
    reference: object
    frame_id: str
    start_delay: float
    wait_for_robots: float
    republish_period: float
    policy: str


def build_setup(values):
    """The :class:`Setup` of the parameter values ``values`` (name -> value), or a ValueError
    (ConfigError, FormationError, TrajectoryError) saying why they are unusable."""
    policy = values['on_infeasible']
    if policy not in POLICIES:
        raise ConfigError('on_infeasible must be one of %s, got %r' % (', '.join(POLICIES), policy))
    formation = load_formation(values['formation'], values['formation_file'] or None)
    namespaces = [str(name) for name in values['robot_namespaces']]
    if namespaces in ([], ['']):
        namespaces = list(formation.names)
    if len(namespaces) != len(formation.slots):
        raise ConfigError('robot_namespaces has %d entries, formation %s has %d slots (%s)' % (
            len(namespaces), formation.name, len(formation.slots), ', '.join(formation.names)))
    for name in namespaces:
        if not _NAMESPACE.match(name):
            raise ConfigError('robot_namespaces: %r is not a ROS namespace (tokens of letters, '
                              'digits and _ separated by /)' % name)
    if len(set(namespaces)) != len(namespaces):
        raise ConfigError('robot_namespaces has duplicates: %s' % ', '.join(namespaces))
    limits = load_slot_limits(load_robot_limits(values['robot_file'] or None),
                              values['formation_file'] or None)
    reference = None
    if values['trajectory_file']:
        reference = load_csv(values['trajectory_file'])
    elif values['trajectory']:
        reference = builtin_trajectory(values['trajectory'], values['trajectories_file'] or None)
    frame = values['frame_id']
    if not isinstance(frame, str) or not frame:
        raise ConfigError('frame_id must be a non-empty frame name, got %r' % (frame,))
    return Setup(formation, tuple(namespaces), limits, reference, frame,
                 float(values['start_delay']), float(values['wait_for_robots']),
                 float(values['republish_period']), policy)


def slot_messages(plan, frame_id, start, namespaces):
    """{namespace: nav_msgs/Path} of the feasible slots of ``plan`` (pose stamps start + t),
    paired with the slot names by the formation's order."""
    bad = set(plan.infeasible_slots())
    return {namespace: trajectory_to_path(plan.slots[slot.name], frame_id, start, timed=True)
            for slot, namespace in zip(plan.formation.slots, namespaces) if slot.name not in bad}


class FormationNode(Node):
    """Publishes one slot path per robot of a formation laid on one formation path."""

    def __init__(self):
        super().__init__(NODE_NAME)
        values = {name: self.declare_parameter(name, default, descriptor).value
                  for name, (default, descriptor) in PARAMETERS.items()}
        self._values = values
        self._setup = build_setup(values)      # raises on a bad parameter: exit code 1
        self._candidate = None
        self._slot_publishers = {}
        self._slot_messages = {}                    # namespace -> last published Path
        self._topic_path = None                      # (Trajectory, frame) of the last topic path
        self._republish_timer = None
        self._wait_timer = None                # polls for the trackers before the first stamp
        self._wait_since = 0.0
        self.create_subscription(Path, INPUT_TOPIC, self._on_path, PATH_QOS)
        self.add_on_set_parameters_callback(self._validate_parameters)
        self.add_post_set_parameters_callback(self._apply_parameters)
        self._install()

    # -- parameters --------------------------------------------------------------------------
    def _validate_parameters(self, parameters):
        values = dict(self._values)
        for parameter in parameters:
            if parameter.name in PARAMETERS:
                values[parameter.name] = parameter.value
        self._candidate = None
        if not {p.name for p in parameters} & set(PARAMETERS):
            return SetParametersResult(successful=True)
        try:
            self._candidate = (values, build_setup(values))
        except (ConfigError, ValueError) as error:
            return SetParametersResult(successful=False, reason=str(error))
        return SetParametersResult(successful=True)

    def _apply_parameters(self, parameters):
        if self._candidate is None:
            return
        self._values, self._setup = self._candidate
        self._candidate = None
        self._install()

    def _install(self):
        """Publishers of the current setup's namespaces, the republish timer, and a plan of
        the built-in/CSV path (or of the last path from the topic)."""
        setup = self._setup
        for namespace in setup.namespaces:
            if namespace not in self._slot_publishers:
                self._slot_publishers[namespace] = self.create_publisher(
                    Path, '%s/%s' % (namespace, SLOT_TOPIC), PATH_QOS)
        if self._republish_timer is not None:
            self.destroy_timer(self._republish_timer)
            self._republish_timer = None
        if setup.republish_period > 0.0:
            self._republish_timer = self.create_timer(setup.republish_period, self._republish)
        if self._wait_timer is not None:
            self.destroy_timer(self._wait_timer)
            self._wait_timer = None
        if setup.reference is not None:
            self._wait_since = self._now()
            self._wait_timer = self.create_timer(WAIT_POLL_PERIOD, self._publish_when_listened)
            self._publish_when_listened()
        elif self._topic_path is not None:
            self._publish_plan(self._topic_path[0], self._topic_path[1], 0.0)
        else:
            self.get_logger().info('formation %s (%d robots: %s): waiting for a timed path on %s'
                                   % (setup.formation.name, len(setup.namespaces),
                                      ', '.join(setup.namespaces),
                                      self.resolve_topic_name(INPUT_TOPIC)))

    def _now(self):
        return self.get_clock().now().nanoseconds * 1e-9

    def _publish_when_listened(self):
        """Stamp and publish the built-in/CSV path once every slot topic has a subscriber (its
        tracker), or after ``wait_for_robots`` seconds with a warning naming the silent ones: a
        tracker that gets its path after the path's start shifts it to start late, and its
        robot would then lag its slot by the delay."""
        setup = self._setup
        deaf = [namespace for namespace in setup.namespaces
                if self._slot_publishers[namespace].get_subscription_count() == 0]
        waited = self._now() - self._wait_since
        if deaf and waited < setup.wait_for_robots:
            return
        self.destroy_timer(self._wait_timer)
        self._wait_timer = None
        if deaf and setup.wait_for_robots > 0.0:
            self.get_logger().warning('no subscriber on %s after wait_for_robots = %g s: '
                                      'publishing anyway' % (', '.join(
                                          self.resolve_topic_name('%s/%s' % (n, SLOT_TOPIC))
                                          for n in deaf), setup.wait_for_robots))
        self._publish_plan(setup.reference, setup.frame_id, self._now() + setup.start_delay)

    # -- paths -------------------------------------------------------------------------------
    def _on_path(self, msg):
        setup = self._setup
        if not msg.poses:
            self._topic_path = None
            empty = Path()
            empty.header = msg.header
            for namespace in setup.namespaces:
                self._slot_messages[namespace] = empty
                self._slot_publishers[namespace].publish(empty)
            self.get_logger().info('empty formation path: empty path (stop) sent to every robot')
            return
        try:
            trajectory = path_to_trajectory(msg, name='formation/path')
            if not trajectory.timed:
                raise FormationError('the path on %s is untimed (equal or zero stamps): a '
                                     'formation needs a timed path' % INPUT_TOPIC)
        except ValueError as error:
            self.get_logger().error('formation path refused, nothing published: %s' % error)
            return
        if setup.reference is not None:
            self.get_logger().info('a path on %s replaces the %s path %r'
                                   % (INPUT_TOPIC, 'CSV' if self._values['trajectory_file']
                                      else 'built-in', setup.reference.name))
        self._topic_path = (trajectory, msg.header.frame_id or setup.frame_id)
        self._publish_plan(trajectory, self._topic_path[1], 0.0)

    def _publish_plan(self, reference, frame_id, start):
        """Plan the formation on ``reference`` (times + ``start`` = the pose stamps), log each
        violation, publish the slot paths the policy allows."""
        setup = self._setup
        log = self.get_logger()
        try:
            plan = plan_formation(reference, setup.formation, setup.limits)
        except ValueError as error:
            log.error('formation %s on %r: %s; nothing published'
                      % (setup.formation.name, reference.name, error))
            return
        names = dict(zip(setup.formation.names, setup.namespaces))
        for violation in plan.violations:
            robot = names[violation.slot]
            log.error('formation %s on %r: %s%s' % (
                setup.formation.name, reference.name, violation,
                '' if robot == violation.slot else ' [robot %s]' % robot))
        if plan.violations and setup.policy == 'refuse_formation':
            log.error('formation %s on %r: %d of %d slot paths infeasible (%s); on_infeasible = '
                      'refuse_formation: no slot path published' % (
                          setup.formation.name, reference.name, len(plan.infeasible_slots()),
                          len(setup.namespaces), ', '.join(plan.infeasible_slots())))
            return
        messages = slot_messages(plan, frame_id, start, setup.namespaces)
        for namespace, message in messages.items():
            self._slot_messages[namespace] = message
            self._slot_publishers[namespace].publish(message)
        speeds = []
        for slot in setup.formation.slots:
            if names[slot.name] in messages:
                trajectory = plan.slots[slot.name]
                speeds.append('%s %.2f m/s' % (names[slot.name], trajectory.length /
                                               max(trajectory.duration, 1e-9)))
        due = start + float(reference.t[0]) - self.get_clock().now().nanoseconds * 1e-9
        log.info('formation %s on %r (%.1f s, %.2f m): %d slot paths published in frame %r, first '
                 'point in %.1f s; mean slot speeds %s%s' % (
                     setup.formation.name, reference.name, reference.duration, reference.length,
                     len(messages), frame_id, due, ', '.join(speeds),
                     '; refused: %s' % ', '.join(plan.infeasible_slots()) if plan.violations else ''))

    def _republish(self):
        for namespace, message in self._slot_messages.items():
            if namespace in self._slot_publishers:
                self._slot_publishers[namespace].publish(message)


def main(args=None):
    """``ros2 run robust_tracker formation_node``: a bad parameter (formation, file, trajectory,
    namespaces) is one error line and exit code 1; SIGINT/SIGTERM at any point exit code 0
    (:mod:`.shutdown`)."""
    return run(FormationNode, NODE_NAME, args, startup_errors=(ConfigError, ValueError, ParameterException))


if __name__ == '__main__':
    sys.exit(main())
