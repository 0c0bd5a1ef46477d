"""A convoy of simulated Pioneers, each following the one ahead (issues 14, 21).

    ros2 launch robust_tracker convoy_sim.launch.py [robots:=3] [trajectory:=figure_eight_step]
        [spacing:=0.8] [reference_delay:=4.0] [cooperative:=true]

* one ``pioneer_sim_node`` (config/pioneer_sim_node.yaml) simulating ``robots`` Pioneers in the
  namespaces ``robot_0`` ... in a column ``spacing`` m apart behind the start of ``trajectory``;
  each robot has ``robot_k/odom``, ``robot_k/ground_truth``, ``robot_k/scan`` and
  ``robot_k/cmd_vel``, and every laser sees the other robots and the walls of the lab that
  config/convoy.yaml's ``rooms`` gives the trajectory;
* robot 0: ``tracker_node`` + ``reference_publisher`` (``trajectory``, first point
  ``reference_delay`` s after its start) in namespace ``robot_0``;
* robot k >= 1: ``leader_follower_node`` (its laser -> the robot ahead -> ``leader_reference``)
  and ``tracker_node`` following ``leader_reference``, in namespace ``robot_k``. Cooperative (the
  default): its ``predecessor/odom`` and ``predecessor/cmd_vel`` are remapped to robot k-1's
  ``odom`` and ``cmd_vel``, whose speed and acceleration drive its reference's feed-forward, the
  laser still giving the gap and heading (docs/convoy.md); ``cooperative:=false``: laser-only, as
  the paper's Sect. 6.1 follower knows its leader only through its own laser and odometry.

Empty arguments take config/convoy.yaml's values (3 robots, figure_eight_step: the figure-eight at
0.2 m/s stepping to 0.3 m/s, 0.8 m column, 4 s).
"""
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node
from launch_ros.substitutions import FindPackageShare

PACKAGE = 'robust_tracker'
REFERENCE_TOPIC = 'leader_reference'   # what leader_follower_node publishes the reference on


def _config(name):
    """The installed share/robust_tracker/config/<name>."""
    return PathJoinSubstitution([FindPackageShare(PACKAGE), 'config', name])


def _convoy(context):
    """The nodes of the convoy, for the ``robots`` count given at launch."""
    from robust_tracker.evaluate.convoy import load_convoy_config
    config = load_convoy_config()

    def value(substitution, cast, default):
        text = substitution.perform(context).strip()
        return cast(text) if text else default

    count = value(LaunchConfiguration('robots'), int, config.robots)
    if count < 2:
        raise RuntimeError('robots must be at least 2 (a leader and one follower), got %d' % count)
    trajectory = value(LaunchConfiguration('trajectory'), str, config.trajectory)
    spacing = value(LaunchConfiguration('spacing'), float, config.spacing)
    delay = value(LaunchConfiguration('reference_delay'), float, config.reference_delay)
    text = LaunchConfiguration('cooperative').perform(context).strip().lower()
    if text not in ('true', 'false'):
        raise RuntimeError("cooperative must be 'true' or 'false', got %r" % text)
    cooperative = text == 'true'
    names = config.names(count)
    sim = {'robots': names, 'start_at_trajectory': trajectory, 'robot_spacing': spacing}
    walls = config.walls(trajectory)               # the lab of config/convoy.yaml's rooms
    if walls:
        sim['walls'] = [float(v) for segment in walls for v in segment]
    actions = [Node(
        package=PACKAGE, executable='pioneer_sim_node', name='pioneer_sim_node', output='screen',
        parameters=[_config('pioneer_sim_node.yaml'), sim])]
    for k, name in enumerate(names):
        if k == 0:
            actions.append(Node(
                package=PACKAGE, executable='reference_publisher', name='reference_publisher',
                namespace=name, output='screen',
                parameters=[_config('reference_publisher.yaml'),
                            {'trajectory': trajectory, 'start_delay': delay}]))
            actions.append(Node(
                package=PACKAGE, executable='tracker_node', name='tracker_node', namespace=name,
                output='screen', parameters=[_config('tracker_node.yaml')]))
            continue
        ahead = names[k - 1]
        actions.append(Node(
            package=PACKAGE, executable='leader_follower_node', name='leader_follower_node',
            namespace=name, output='screen',
            parameters=[_config('leader_follower_node.yaml'), {'cooperative': cooperative}],
            remappings=[('predecessor/odom', '/%s/odom' % ahead),
                        ('predecessor/cmd_vel', '/%s/cmd_vel' % ahead)]))
        actions.append(Node(
            package=PACKAGE, executable='tracker_node', name='tracker_node', namespace=name,
            output='screen', parameters=[_config('tracker_node.yaml')],
            remappings=[('path', REFERENCE_TOPIC)]))
    return actions


def generate_launch_description():
    return LaunchDescription([
        DeclareLaunchArgument('robots', default_value='',
                              description="number of robots (robot_0 leads); '' = config/convoy.yaml (3)"),
        DeclareLaunchArgument('trajectory', default_value='',
                              description="built-in trajectory of robot_0; '' = config/convoy.yaml "
                                          '(figure_eight_step)'),
        DeclareLaunchArgument('spacing', default_value='',
                              description="start column spacing [m]; '' = config/convoy.yaml"),
        DeclareLaunchArgument('reference_delay', default_value='',
                              description="seconds from start to robot_0's first reference point; "
                                          "'' = config/convoy.yaml"),
        DeclareLaunchArgument('cooperative', default_value='true',
                              description="true: each follower also takes its predecessor's odom "
                                          "and cmd_vel (CACC); false: laser-only"),
        OpaqueFunction(function=_convoy),
    ])
