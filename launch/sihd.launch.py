"""Launch ``sihd_node`` with the shipped CRAFT parameters.

``ros2 launch sihd_ros sihd.launch.py [params_file:=...] [node_name:=...]
[namespace:=...] [input_topic:=...] [use_sim_time:=true] [log_level:=debug]``

The arguments and their defaults are plain data (:data:`ARGUMENTS`,
:func:`default_params_file`) so that they can be checked without ``launch``;
``launch`` and ``launch_ros`` are imported in :func:`generate_launch_description`.
"""

from __future__ import annotations

import os

PACKAGE = 'sihd_ros'


def default_params_file() -> str:
    """Return the installed ``config/craft.yaml`` of the package."""
    from ament_index_python.packages import get_package_share_directory
    return os.path.join(get_package_share_directory(PACKAGE), 'config', 'craft.yaml')


#: (name, default, description) of each launch argument; None: default_params_file().
ARGUMENTS = (
    ('params_file', None, 'ROS 2 parameter YAML of the node (keyed /**)'),
    ('node_name', 'sihd_node', 'Name of the node'),
    ('namespace', '', 'Namespace of the node (and of its ~/ outputs)'),
    ('input_topic', 'joint_states', 'sensor_msgs/JointState topic to estimate from'),
    ('use_sim_time', 'false', 'Take ROS time from /clock (e.g. sihd_play --clock)'),
    ('log_level', 'info', 'Log level of the node: debug, info, warn, error'),
)


#: Prefix of the node's command: SIGINT and SIGTERM ignored from its exec until its own
#: handler takes them (sihd_ros.ros.stop_signals, the first thing the node does). A Ctrl-C
#: while Python itself starts, before any of the package's code runs, is then dropped
#: instead of ending the node with a traceback; launch's SIGTERM, 5 s later, still stops
#: it cleanly. The user's --launch-prefix (gdb, valgrind, ...) follows it.
IGNORE_STOP_SIGNALS_UNTIL_HANDLED = 'sh -c \'trap "" INT TERM; exec "$0" "$@"\' '


def generate_launch_description():
    """Return the launch description: the arguments and the node."""
    from launch import LaunchDescription
    from launch.actions import DeclareLaunchArgument
    from launch.substitutions import LaunchConfiguration
    from launch_ros.actions import Node
    from launch_ros.parameter_descriptions import ParameterValue

    declared = [DeclareLaunchArgument(name, default_value=default_params_file()
                                      if default is None else default, description=text)
                for name, default, text in ARGUMENTS]
    node = Node(
        package=PACKAGE, executable='sihd_node', exec_name='sihd_node', output='screen',
        name=LaunchConfiguration('node_name'), namespace=LaunchConfiguration('namespace'),
        parameters=[LaunchConfiguration('params_file'), {
            'use_sim_time': ParameterValue(LaunchConfiguration('use_sim_time'), value_type=bool)}],
        remappings=[('joint_states', LaunchConfiguration('input_topic'))],
        ros_arguments=['--log-level', LaunchConfiguration('log_level')],
        prefix=[IGNORE_STOP_SIGNALS_UNTIL_HANDLED,
                LaunchConfiguration('launch-prefix', default='')])
    return LaunchDescription([*declared, node])
