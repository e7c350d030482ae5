"""Start the suite on a full ROS 2 install:

    ros2 launch uav_payload_bringup uav_payload.launch.py [namespace:=/drone1] [lockstep:=true]
        [params_file:=/path/to/uav_payload.yaml] [record:=false] [bag_directory:=bags]
        [nodes:=estimator_node,controller_node]   # one host's share of a suite split across hosts

The same processes with the same per-node settings (uav_payload_bringup.overrides) as the project's
launcher (uav_payload_bringup.launcher), which is what runs where `ros2 launch` is not available.
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from uav_payload_ros.middleware import suite_environment
from uav_payload_bringup.overrides import SUITE_NODES, node_overrides, selected_nodes
from uav_payload_core.contract import RECORDER_NODE


def _flag(context, name: str) -> bool:
    return LaunchConfiguration(name).perform(context).lower() in ('true', '1', 'yes')


def _nodes(context):
    params_file = LaunchConfiguration('params_file').perform(context)
    namespace = LaunchConfiguration('namespace').perform(context)
    chosen = selected_nodes(LaunchConfiguration('nodes').perform(context))
    # as the project's launcher: a host without the recorder records nothing (and its sim, if any,
    # does not wait for one)
    record = _flag(context, 'record') and (chosen is None or RECORDER_NODE in chosen)
    overrides = node_overrides(lockstep=_flag(context, 'lockstep'), record=record,
                               bag_directory=LaunchConfiguration('bag_directory').perform(context),
                               params_file=params_file)
    # the middleware settings of the project's launcher (UDP, no shared memory: middleware.py)
    environment = suite_environment(os.environ)
    return [Node(package=package, executable=executable, name=executable, namespace=namespace, output='screen',
                 parameters=[params_file, overrides.get(executable, {})], additional_env=environment)
            for package, executable in SUITE_NODES
            if (record or executable != RECORDER_NODE) and (chosen is None or executable in chosen)]


def generate_launch_description():
    default_params = os.path.join(get_package_share_directory('uav_payload_bringup'), 'config', 'uav_payload.yaml')
    return LaunchDescription([
        DeclareLaunchArgument('params_file', default_value=default_params, description='ROS 2 parameters file'),
        DeclareLaunchArgument('namespace', default_value='', description='namespace of every node'),
        DeclareLaunchArgument('lockstep', default_value='false', description='simulated time, lockstep stepping'),
        DeclareLaunchArgument('record', default_value='true', description='record a bag with the recorder node'),
        DeclareLaunchArgument('bag_directory', default_value='bags', description='folder of the bags'),
        DeclareLaunchArgument('nodes', default_value='',
                              description='comma-separated: start only these (one host of a split suite); empty: all'),
        OpaqueFunction(function=_nodes),
    ])
