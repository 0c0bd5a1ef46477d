"""A formation of simulated Pioneers, each on its own robust tracker (issue 14, paper Sect. 7).

    ros2 launch robust_tracker formation_sim.launch.py [formation:=diamond_1m] [trajectory:=sinusoid]
        [trajectories_file:=formation_trajectories.yaml] [start_delay:=2.0]
        [use_stamped_cmd_vel:=false]

For each slot of the formation (config/formations.yaml) one robot in the namespace of the slot's
name (robot_0, robot_1, ...):

* ``pioneer_sim_node`` (config/pioneer_sim_node.yaml) started on its slot's initial pose (the
  first point of its slot path, facing along it), without a laser;
* ``tracker_node`` (config/tracker_node.yaml) on that robot's ``odom`` and ``path``;

and one ``formation_node`` (config/formation_node.yaml) that lays the formation on the built-in
``trajectory`` of ``trajectories_file`` (a file name in share/robust_tracker/config, or a path;
default the formation-scale built-ins of config/formation_trajectories.yaml) and publishes each
slot's path on ``robot_k/path``. A slot path a robot cannot follow is reported by formation_node
and not published (its on_infeasible parameter): e.g. ``trajectories_file:=trajectories.yaml``
(the package's sinusoid is too tight for the 1 m diamond).
"""
import os

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node
from launch_ros.substitutions import FindPackageShare

PACKAGE = 'robust_tracker'


def _config(name):
    """The installed share/robust_tracker/config/<name>."""
    return PathJoinSubstitution([FindPackageShare(PACKAGE), 'config', name])


def _robots(context):
    """One simulator and one tracker per slot, started on the slot's initial pose, and the
    formation node."""
    from robust_tracker.reference.formation import load_formation, slot_trajectories
    from robust_tracker.reference.trajectories import builtin_trajectory
    formation_name = LaunchConfiguration('formation').perform(context)
    trajectory = LaunchConfiguration('trajectory').perform(context)
    trajectories = LaunchConfiguration('trajectories_file').perform(context)
    if os.sep not in trajectories:
        trajectories = _config(trajectories).perform(context)
    stamped = LaunchConfiguration('use_stamped_cmd_vel').perform(context) == 'true'
    start_delay = float(LaunchConfiguration('start_delay').perform(context))
    formation = load_formation(formation_name, _config('formations.yaml').perform(context))
    slots = slot_trajectories(builtin_trajectory(trajectory, trajectories), formation)
    actions = []
    for slot in formation.slots:
        x, y, theta = slots[slot.name].initial_pose()
        actions.append(Node(
            package=PACKAGE, executable='pioneer_sim_node', name='pioneer_sim_node',
            namespace=slot.name, output='screen',
            parameters=[_config('pioneer_sim_node.yaml'), {
                'initial_x': x, 'initial_y': y, 'initial_theta': theta,
                'publish_scan': False, 'use_stamped_cmd_vel': stamped,
            }]))
        actions.append(Node(
            package=PACKAGE, executable='tracker_node', name='tracker_node',
            namespace=slot.name, output='screen',
            parameters=[_config('tracker_node.yaml'), {'use_stamped_cmd_vel': stamped}]))
    actions.append(Node(
        package=PACKAGE, executable='formation_node', name='formation_node', output='screen',
        parameters=[_config('formation_node.yaml'), {
            'formation': formation_name, 'trajectory': trajectory,
            'trajectories_file': trajectories, 'start_delay': start_delay,
        }]))
    return actions


def generate_launch_description():
    return LaunchDescription([
        DeclareLaunchArgument('formation', default_value='diamond_1m',
                              description='formation of config/formations.yaml'),
        DeclareLaunchArgument('trajectory', default_value='sinusoid',
                              description='built-in formation path (a name of trajectories_file)'),
        DeclareLaunchArgument('trajectories_file', default_value='formation_trajectories.yaml',
                              description='YAML of the built-ins: a file of '
                                          'share/robust_tracker/config or a path'),
        DeclareLaunchArgument('start_delay', default_value='2.0',
                              description='seconds from publication to the first slot point'),
        DeclareLaunchArgument('use_stamped_cmd_vel', default_value='false',
                              choices=['true', 'false'],
                              description='cmd_vel as geometry_msgs/TwistStamped'),
        OpaqueFunction(function=_robots),
    ])
