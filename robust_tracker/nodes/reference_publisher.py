"""ROS 2 node publishing a reference trajectory as a nav_msgs/Path for the tracker node.

Parameters
  ``trajectory`` (string, default 'sinusoid'): a built-in, one of
      :data:`robust_tracker.reference.trajectories.BUILTIN_TRAJECTORIES` (seed paper Sect. 6).
  ``trajectory_file`` (string, default ''): a ``t,x,y[,theta]`` CSV file; overrides ``trajectory``.
  ``frame_id`` (string, default 'odom'): the path's frame (must be the odometry frame of the
      tracker, which has no tf2).
  ``timed`` (bool, default true): stamp pose i with start + t[i] (start = now + ``start_delay``);
      false publishes zero stamps, an untimed geometric path.
  ``start_delay`` (double [s], default 1.0): time between publication and the first reference point.
  ``republish_period`` (double [s], default 0 = once): republish the same message (same
      stamps, so a tracker already following it does not restart) this often.

Topic ``path`` (nav_msgs/Path, reliable + transient-local, depth 1): a subscriber that joins
later still receives the path. A bad trajectory name or file gives one error line and exit code 1.
"""
from .shutdown import QuietImports, run
_IMPORTS = QuietImports(__name__, 'reference_publisher')   # a signal during the imports below: exit 0

import sys  # noqa: E402

from nav_msgs.msg import Path  # noqa: E402
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor  # noqa: E402
from rclpy.node import Node  # noqa: E402
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402

from ..config import ConfigError  # noqa: E402
from .conversions import trajectory_to_path  # noqa: E402
from ..reference.trajectories import (BUILTIN_TRAJECTORIES, builtin_trajectory,  # noqa: E402
                                      load_csv)
_IMPORTS.done()

PATH_QOS = QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)


def _range(low, high):
    return [FloatingPointRange(from_value=low, to_value=high, step=0.0)]


def load_reference(name, path):
    """The trajectory to publish: the CSV ``path`` if non-empty, else the built-in ``name``.
    Raises TrajectoryError / ConfigError (ValueError subclasses) with the reason."""
    if path:
        return load_csv(path)
    return builtin_trajectory(name)


class ReferencePublisher(Node):
    """Publishes one reference path (transient-local), optionally republished periodically."""

    def __init__(self):
        super().__init__('reference_publisher')
        self.declare_parameter('trajectory', 'sinusoid', ParameterDescriptor(
            description='built-in trajectory: ' + ', '.join(BUILTIN_TRAJECTORIES)))
        self.declare_parameter('trajectory_file', '', ParameterDescriptor(
            description="t,x,y[,theta] CSV file (overrides trajectory); '' = use trajectory"))
        self.declare_parameter('frame_id', 'odom', ParameterDescriptor(
            description='frame of the path (the odometry frame of the tracker)'))
        self.declare_parameter('timed', True, ParameterDescriptor(
            description='stamp poses with start + t (timed) or zero (untimed geometric path)'))
        self.declare_parameter('start_delay', 1.0, ParameterDescriptor(
            description='seconds from publication to the first reference point',
            floating_point_range=_range(0.0, 3600.0)))
        self.declare_parameter('republish_period', 0.0, ParameterDescriptor(
            description='republish the same path every this many seconds (0 = once)',
            floating_point_range=_range(0.0, 3600.0)))
        name = self.get_parameter('trajectory').value
        path = self.get_parameter('trajectory_file').value
        self.trajectory = load_reference(name, path)   # raises on a bad name or file
        timed = self.get_parameter('timed').value
        start = self.get_clock().now().nanoseconds * 1e-9 + self.get_parameter('start_delay').value
        self.message = trajectory_to_path(self.trajectory, self.get_parameter('frame_id').value,
                                          start, timed=timed)
        self.publisher = self.create_publisher(Path, 'path', PATH_QOS)
        self.publisher.publish(self.message)
        self.get_logger().info('published %s path %r: %d poses, %.2f m in frame %r%s' % (
            'timed' if timed else 'untimed', self.trajectory.name, len(self.trajectory),
            self.trajectory.length, self.message.header.frame_id,
            ', first point in %.1f s' % self.get_parameter('start_delay').value if timed else ''))
        period = self.get_parameter('republish_period').value
        if period > 0.0:
            self.create_timer(period, lambda: self.publisher.publish(self.message))


def main(args=None):
    """``ros2 run robust_tracker reference_publisher``: a bad trajectory name or file is one
    error line and exit code 1; SIGINT/SIGTERM at any point exit code 0 (:mod:`.shutdown`)."""
    # TrajectoryError and ConfigError are ValueErrors: one line, no traceback
    return run(ReferencePublisher, 'reference_publisher', args,
               startup_errors=(ConfigError, ValueError))


if __name__ == '__main__':
    sys.exit(main())
