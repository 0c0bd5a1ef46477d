"""Closed-loop path tracking in simulation (seed paper Sect. 6, Figs. 10-12).

    ros2 launch robust_tracker tracking_sim.launch.py [trajectory:=abrupt] [odom_noise:=false]
                                                      [use_stamped_cmd_vel:=false]
                                                      [trajectory_file:=my_path.csv]
                                                      [robot_file:=my_base.yaml]
                                                      [controller_file:=my_controller.yaml]

Starts three nodes of this package, each with its parameter file from the installed
share/robust_tracker/config:

* ``pioneer_sim_node`` (config/pioneer_sim_node.yaml): the simulated Pioneer 2DX, started at the
  built-in trajectory's initial pose (``start_at_trajectory``), or at the origin facing +x when a
  ``trajectory_file`` is given; cmd_vel in, odom out;
* ``tracker_node`` (config/tracker_node.yaml): the robust H-infinity tracker; odom and path in,
  cmd_vel out;
* ``reference_publisher`` (config/reference_publisher.yaml): the built-in ``trajectory`` (or the
  ``t,x,y[,theta]`` CSV ``trajectory_file``) as a nav_msgs/Path on ``path``.

``robot_file`` (from ``identify_base``) goes to both the simulator and the tracker, and
``controller_file`` (from ``design_controller --robot``) to the tracker: your own base in the loop.

All topics are relative, so ``PushRosNamespace`` / ``__ns`` puts the whole loop in a namespace.
"""
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution, PythonExpression
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue
from launch_ros.substitutions import FindPackageShare

PACKAGE = 'robust_tracker'
# robust_tracker.reference.trajectories.BUILTIN_TRAJECTORIES (test_launch_files checks they agree)
TRAJECTORIES = ('abrupt', 'sinusoid', 'line_offset', 'circle', 'figure_eight')


def _config(name):
    """The installed share/robust_tracker/config/<name>."""
    return PathJoinSubstitution([FindPackageShare(PACKAGE), 'config', name])


def generate_launch_description():
    trajectory = LaunchConfiguration('trajectory')
    odom_noise = LaunchConfiguration('odom_noise')
    stamped = LaunchConfiguration('use_stamped_cmd_vel')
    trajectory_file = LaunchConfiguration('trajectory_file')
    robot_file = LaunchConfiguration('robot_file')
    controller_file = LaunchConfiguration('controller_file')
    # the simulator starts on the built-in trajectory, or at the origin for a trajectory file
    start_at = PythonExpression(["'' if '", trajectory_file, "' else '", trajectory, "'"])
    return LaunchDescription([
        DeclareLaunchArgument('trajectory', default_value='abrupt', choices=list(TRAJECTORIES),
                              description='built-in reference trajectory to track'),
        DeclareLaunchArgument('odom_noise', default_value='false', choices=['true', 'false'],
                              description='simulate wheel-odometry errors (config/pioneer2dx.yaml)'),
        DeclareLaunchArgument('use_stamped_cmd_vel', default_value='false',
                              choices=['true', 'false'],
                              description='cmd_vel as geometry_msgs/TwistStamped'),
        DeclareLaunchArgument('trajectory_file', default_value='',
                              description="t,x,y[,theta] CSV to track instead of the built-in "
                                          "trajectory (starting at the origin facing +x); '' = "
                                          "the built-in"),
        DeclareLaunchArgument('robot_file', default_value='',
                              description="robot YAML for the simulated base and the tracker's "
                                          "limits (identify_base); '' = config/pioneer2dx.yaml"),
        DeclareLaunchArgument('controller_file', default_value='',
                              description="controller YAML (design_controller); '' = the "
                                          "tracker's configured one"),
        Node(
            package=PACKAGE, executable='pioneer_sim_node', name='pioneer_sim_node',
            output='screen',
            parameters=[_config('pioneer_sim_node.yaml'), {
                'start_at_trajectory': ParameterValue(start_at, value_type=str),
                'odom_noise': ParameterValue(odom_noise, value_type=bool),
                'use_stamped_cmd_vel': ParameterValue(stamped, value_type=bool),
                'robot_file': ParameterValue(robot_file, value_type=str),
            }]),
        Node(
            package=PACKAGE, executable='tracker_node', name='tracker_node', output='screen',
            parameters=[_config('tracker_node.yaml'), {
                'use_stamped_cmd_vel': ParameterValue(stamped, value_type=bool),
                'robot_file': ParameterValue(robot_file, value_type=str),
                'controller_file': ParameterValue(controller_file, value_type=str),
            }]),
        Node(
            package=PACKAGE, executable='reference_publisher', name='reference_publisher',
            output='screen',
            parameters=[_config('reference_publisher.yaml'), {
                'trajectory': ParameterValue(trajectory, value_type=str),
                'trajectory_file': ParameterValue(trajectory_file, value_type=str),
            }]),
    ])
