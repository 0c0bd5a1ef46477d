"""Closed-loop path tracking in simulation (seed paper Sect. 6, Figs. 10-12), and the navigation
workflows of docs/navigation.md.

    ros2 launch robust_tracker tracking_sim.launch.py [trajectory:=abrupt] [odom_noise:=false]
                                                      [use_stamped_cmd_vel:=false]
                                                      [trajectory_file:=my_path.csv]
                                                      [robot_file:=my_base.yaml]
                                                      [controller_file:=my_controller.yaml]
        navigation (docs/navigation.md):              [timed:=true] [path_frame:=odom]
                                                      [localization_offset:='[1.0, 0.0, 0.3]']
                                                      [localization_topic:=localization]
                                                      [localization_type:=pose]
                                                      [goal_heading_tolerance:=0.02]
                                                      [obstacles:='[2.0, 0.0, 0.3, 0.3]']
                                                      [safety_scan_topic:=scan]
                                                      [slowdown_time:=2.0] [stop_distance:=0.2]

Starts three nodes of this package, each with its parameter file from the installed
share/robust_tracker/config:

* ``pioneer_sim_node`` (config/pioneer_sim_node.yaml): the simulated Pioneer 2DX, started at the
  built-in trajectory's initial pose (``start_at_trajectory``; in the map frame when the path is
  in it), or at the origin facing +x when a ``trajectory_file`` is given; cmd_vel in, odom out;
  ``obstacles`` (boxes it simulates) and ``localization_offset`` (the map->odom transform of a
  simulated localiser publishing ``localization``) when given;
* ``tracker_node`` (config/tracker_node.yaml): the robust H-infinity tracker; odom and path in,
  cmd_vel out; the localisation, goal-heading and safety-stop parameters when given;
* ``reference_publisher`` (config/reference_publisher.yaml): the built-in ``trajectory`` (or the
  ``t,x,y[,theta]`` CSV ``trajectory_file``) as a nav_msgs/Path on ``path``, in ``path_frame``,
  timed or not (``timed``).

``robot_file`` (from ``identify_base``) goes to both the simulator and the tracker, and
``controller_file`` (from ``design_controller --robot``) to the tracker: your own base in the loop.

All topics are relative, so ``PushRosNamespace`` / ``__ns`` puts the whole loop in a namespace.
"""
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution, PythonExpression
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue
from launch_ros.substitutions import FindPackageShare

PACKAGE = 'robust_tracker'
# robust_tracker.reference.trajectories.BUILTIN_TRAJECTORIES (test_launch_files checks they agree)
TRAJECTORIES = ('abrupt', 'sinusoid', 'line_offset', 'circle', 'figure_eight')
# ... and the built-in of the navigation workflows (docs/navigation.md)
TRAJECTORY_CHOICES = ('abrupt', 'sinusoid', 'line_offset', 'circle', 'figure_eight', 'parking')


def _config(name):
    """The installed share/robust_tracker/config/<name>."""
    return PathJoinSubstitution([FindPackageShare(PACKAGE), 'config', name])


def _number_list(context, argument, name, lengths):
    """The launch ``argument`` (named ``name``) as a list of numbers (YAML '[1.0, 0.0, 0.3]'),
    [] when empty; a list of another length than ``lengths`` allows is refused with the reason."""
    import yaml
    text = argument.perform(context).strip()
    try:
        value = yaml.safe_load(text) if text else []
    except yaml.YAMLError:
        value = None
    if value is None:
        value = []
    if not (isinstance(value, list) and all(isinstance(v, (int, float)) and not isinstance(v, bool)
                                            for v in value) and lengths(len(value))):
        raise RuntimeError('%s:=%r is not a list of numbers of a usable length' % (name, text))
    return [float(v) for v in value]


def _nodes(context):
    """The three nodes; the list parameters (obstacles, localization_offset) only when given
    (a ROS parameter file cannot hold an empty list)."""
    trajectory = LaunchConfiguration('trajectory')
    odom_noise = LaunchConfiguration('odom_noise')
    stamped = LaunchConfiguration('use_stamped_cmd_vel')
    trajectory_file = LaunchConfiguration('trajectory_file')
    robot_file = LaunchConfiguration('robot_file')
    controller_file = LaunchConfiguration('controller_file')
    # the simulator starts on the built-in trajectory, or at the origin for a trajectory file
    start_at = PythonExpression(["'' if '", trajectory_file, "' else '", trajectory, "'"])
    simulated = {}
    obstacles = _number_list(context, LaunchConfiguration('obstacles'), 'obstacles',
                             lambda n: n % 4 == 0)
    if obstacles:
        simulated['obstacles'] = obstacles
    offset = _number_list(context, LaunchConfiguration('localization_offset'),
                          'localization_offset', lambda n: n in (0, 3))
    if offset:
        simulated['localization_offset'] = offset
        if (LaunchConfiguration('path_frame').perform(context) != 'odom'
                and not trajectory_file.perform(context)):
            # the path in the map frame: the robot starts on its first pose there
            from robust_tracker.reference.frames import compose, inverse
            from robust_tracker.reference.trajectories import builtin_trajectory
            start = compose(inverse(offset),
                            builtin_trajectory(trajectory.perform(context)).initial_pose())
            simulated.update(start_at_trajectory='', initial_x=start[0], initial_y=start[1],
                             initial_theta=start[2])
    # the tracker's navigation numbers only when given: its own defaults otherwise
    navigation = {}
    for name, argument in (('goal_heading_tolerance', LaunchConfiguration('goal_heading_tolerance')),
                           ('slowdown_time', LaunchConfiguration('slowdown_time')),
                           ('stop_distance', LaunchConfiguration('stop_distance'))):
        text = argument.perform(context).strip()
        if text:
            navigation[name] = float(text)
    return [
        Node(
            package=PACKAGE, executable='pioneer_sim_node', name='pioneer_sim_node',
            output='screen',
            parameters=[_config('pioneer_sim_node.yaml'), {
                'start_at_trajectory': ParameterValue(start_at, value_type=str),
                'odom_noise': ParameterValue(odom_noise, value_type=bool),
                'use_stamped_cmd_vel': ParameterValue(stamped, value_type=bool),
                'robot_file': ParameterValue(robot_file, value_type=str),
            }, simulated]),
        Node(
            package=PACKAGE, executable='tracker_node', name='tracker_node', output='screen',
            parameters=[_config('tracker_node.yaml'), {
                'use_stamped_cmd_vel': ParameterValue(stamped, value_type=bool),
                'robot_file': ParameterValue(robot_file, value_type=str),
                'controller_file': ParameterValue(controller_file, value_type=str),
                'localization_topic': ParameterValue(LaunchConfiguration('localization_topic'),
                                                     value_type=str),
                'localization_type': ParameterValue(LaunchConfiguration('localization_type'),
                                                    value_type=str),
                'safety_scan_topic': ParameterValue(LaunchConfiguration('safety_scan_topic'),
                                                    value_type=str),
            }, navigation]),
        Node(
            package=PACKAGE, executable='reference_publisher', name='reference_publisher',
            output='screen',
            parameters=[_config('reference_publisher.yaml'), {
                'trajectory': ParameterValue(trajectory, value_type=str),
                'trajectory_file': ParameterValue(trajectory_file, value_type=str),
                'frame_id': ParameterValue(LaunchConfiguration('path_frame'), value_type=str),
                'timed': ParameterValue(LaunchConfiguration('timed'), value_type=bool),
            }]),
    ]


def generate_launch_description():
    return LaunchDescription([
        DeclareLaunchArgument('trajectory', default_value='abrupt',
                              choices=list(TRAJECTORY_CHOICES),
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
        DeclareLaunchArgument('timed', default_value='true', choices=['true', 'false'],
                              description='publish the path timed (pose stamps) or untimed'),
        DeclareLaunchArgument('path_frame', default_value='odom',
                              description="the path's frame: odom, or map with a localiser"),
        DeclareLaunchArgument('localization_offset', default_value='',
                              description="[x, y, theta]: the simulator's localiser publishes "
                                          "localization with this map->odom transform; '' = none"),
        DeclareLaunchArgument('localization_topic', default_value='',
                              description="the tracker's localiser topic (localization for the "
                                          "simulated one); '' = none"),
        DeclareLaunchArgument('localization_type', default_value='pose',
                              choices=['pose', 'odometry'],
                              description='PoseWithCovarianceStamped (pose) or Odometry'),
        DeclareLaunchArgument('goal_heading_tolerance', default_value='',
                              description="[rad] turn to the final heading at the goal; '' = the "
                                          "tracker's (0: off)"),
        DeclareLaunchArgument('obstacles', default_value='',
                              description="[x, y, width, length, ...] boxes in the odom frame for "
                                          "the simulator; '' = none"),
        DeclareLaunchArgument('safety_scan_topic', default_value='',
                              description="the tracker's safety laser (scan for the simulated "
                                          "one); '' = no safety stop"),
        DeclareLaunchArgument('slowdown_time', default_value='',
                              description="[s] plan swept for laser returns; '' = the tracker's"),
        DeclareLaunchArgument('stop_distance', default_value='',
                              description="[m] stop with returns this close ahead; '' = the "
                                          "tracker's"),
        OpaqueFunction(function=_nodes),
    ])
