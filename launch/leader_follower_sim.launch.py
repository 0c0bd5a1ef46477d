"""Leader-robot following in simulation (seed paper Sect. 6.1, Fig. 13).

    ros2 launch robust_tracker leader_follower_sim.launch.py [leader_trajectory:=figure_eight]
        [leader_start_delay:=2.0] [odom_noise:=false] [reference_topic:=REFERENCE_TOPIC]

* ``pioneer_sim_node`` (config/pioneer_sim_node.yaml): the follower plus a leader Pioneer driving
  the built-in ``leader_trajectory`` from 1.5 m ahead of the follower (``leader_initial_*``),
  after ``leader_start_delay``; publishes odom, the follower's laser ``scan`` and ``leader/odom``
  (ground truth, for plots only: no controller reads it);
* ``leader_follower_node`` (config/leader_follower_node.yaml): finds the leader in ``scan``,
  tracks it in the odometry frame and publishes the follower's reference;
* ``tracker_node`` (config/tracker_node.yaml): the same robust H-infinity tracker as for a planned
  path, its ``path`` input remapped to the follower's reference topic (``reference_topic``).

As in the paper, the follower knows the leader only through its own laser and odometry.
"""
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue
from launch_ros.substitutions import FindPackageShare

PACKAGE = 'robust_tracker'
# robust_tracker.reference.trajectories.BUILTIN_TRAJECTORIES (test_launch_files checks they agree)
TRAJECTORIES = ('abrupt', 'sinusoid', 'line_offset', 'circle', 'figure_eight')
REFERENCE_TOPIC = 'leader_reference'   # what leader_follower_node publishes the reference on


def _config(name):
    """The installed share/robust_tracker/config/<name>."""
    return PathJoinSubstitution([FindPackageShare(PACKAGE), 'config', name])


def generate_launch_description():
    odom_noise = LaunchConfiguration('odom_noise')
    reference = LaunchConfiguration('reference_topic')
    return LaunchDescription([
        DeclareLaunchArgument('leader_trajectory', default_value='figure_eight',
                              choices=list(TRAJECTORIES),
                              description='built-in trajectory the leader drives'),
        DeclareLaunchArgument('leader_start_delay', default_value='2.0',
                              description='seconds the leader waits before driving'),
        DeclareLaunchArgument('odom_noise', default_value='false', choices=['true', 'false'],
                              description='simulate wheel-odometry errors of the follower'),
        DeclareLaunchArgument('reference_topic', default_value=REFERENCE_TOPIC,
                              description='topic of the follower reference (nav_msgs/Path) that '
                                          'tracker_node follows'),
        Node(
            package=PACKAGE, executable='pioneer_sim_node', name='pioneer_sim_node',
            output='screen',
            parameters=[_config('pioneer_sim_node.yaml'), {
                'leader_mode': 'trajectory',
                'leader_trajectory': ParameterValue(LaunchConfiguration('leader_trajectory'),
                                                    value_type=str),
                'leader_start_delay': ParameterValue(LaunchConfiguration('leader_start_delay'),
                                                     value_type=float),
                'odom_noise': ParameterValue(odom_noise, value_type=bool),
            }]),
        Node(
            package=PACKAGE, executable='leader_follower_node', name='leader_follower_node',
            output='screen',
            parameters=[_config('leader_follower_node.yaml')]),
        Node(
            package=PACKAGE, executable='tracker_node', name='tracker_node', output='screen',
            parameters=[_config('tracker_node.yaml')],
            remappings=[('path', reference)]),
    ])
