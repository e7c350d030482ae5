"""Start the suite on a full ROS 2 install:

    ros2 launch uav_payload_bringup uav_payload.launch.py [namespace:=/drone1] [lockstep:=true]
        [params_file:=/path/to/uav_payload.yaml] [record:=false] [bag_directory:=bags]

The same processes as the project's launcher (uav_payload_bringup.launcher), which is what runs
where `ros2 launch` is not available.
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def _nodes(context):
    params_file = LaunchConfiguration('params_file').perform(context)
    namespace = LaunchConfiguration('namespace').perform(context)
    lockstep = LaunchConfiguration('lockstep').perform(context).lower() in ('true', '1', 'yes')
    record = LaunchConfiguration('record').perform(context).lower() in ('true', '1', 'yes')
    bag_directory = LaunchConfiguration('bag_directory').perform(context)
    sim_time = {'use_sim_time': lockstep}
    nodes = []
    if record:
        nodes.append(Node(package='uav_payload_bringup', executable='recorder_node', name='recorder_node',
                          namespace=namespace, output='screen',
                          parameters=[params_file, sim_time, {'bag_directory': bag_directory,
                                                              'params_file': params_file}]))
    nodes += [
        Node(package='uav_payload_estimation', executable='estimator_node', name='estimator_node',
             namespace=namespace, output='screen', parameters=[params_file, sim_time]),
        Node(package='uav_payload_control', executable='controller_node', name='controller_node',
             namespace=namespace, output='screen', parameters=[params_file, sim_time]),
        Node(package='uav_payload_sim', executable='sim_node', name='sim_node', namespace=namespace,
             output='screen',
             parameters=[params_file, {'time_mode': 'lockstep' if lockstep else 'realtime',
                                       'start_subscribers': 2 if record else 1,
                                       'start_delay_s': 1.0}]),
    ]
    return nodes


def generate_launch_description():
    default_params = os.path.join(get_package_share_directory('uav_payload_bringup'), 'config', 'uav_payload.yaml')
    return LaunchDescription([
        DeclareLaunchArgument('params_file', default_value=default_params, description='ROS 2 parameters file'),
        DeclareLaunchArgument('namespace', default_value='', description='namespace of every node'),
        DeclareLaunchArgument('lockstep', default_value='false', description='simulated time, lockstep stepping'),
        DeclareLaunchArgument('record', default_value='true', description='record a bag with the recorder node'),
        DeclareLaunchArgument('bag_directory', default_value='bags', description='folder of the bags'),
        OpaqueFunction(function=_nodes),
    ])
