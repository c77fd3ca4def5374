# Copyright 2026 The bspline_pnp Authors
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""Bring up the pick-and-place planner on a full ROS 2 install.

    ros2 launch bspline_pnp pick_place.launch.py [planner_config:=FILE] [simulator_config:=FILE]
        [namespace:=/cell1] [trajectory_topic:=/joint_trajectory_controller/joint_trajectory]
        [simulator:=false] [record:=true bag:=DIR]

Starts the planner and the simulator nodes with their files (default: the package's
planner.yaml and simulator.yaml), and with record:=true the recorder into bag:=DIR; the
planner offers its service only once the simulator (and, with record:=true, the recorder)
subscribe to its trajectory (wait_for_subscribers). At shutdown launch signals every node
at once; each leaves within a second or two. With simulator:=false the simulator is not
started: the robot's own driver publishes joint_states and executes the trajectory topic.
Without ``ros2 launch``, ``bspline-pnp bringup`` starts the same nodes.
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution, \
    PythonExpression
from launch_ros.actions import Node
from launch_ros.substitutions import FindPackageShare


def generate_launch_description():
    """Declare the configuration arguments and the nodes."""
    planner_config = LaunchConfiguration('planner_config')
    simulator_config = LaunchConfiguration('simulator_config')
    namespace = LaunchConfiguration('namespace')
    remap = [('joint_trajectory', LaunchConfiguration('trajectory_topic'))]
    # the simulator (or the robot's driver), and the recorder when there is one, subscribe
    # to the trajectory
    subscribers = PythonExpression(["2 if '", LaunchConfiguration('record'),
                                    "'.lower() == 'true' else 1"])
    return LaunchDescription([
        DeclareLaunchArgument('simulator', default_value='true',
                              description='start the simulator; false: the robot driver '
                              'publishes joint_states and executes the trajectory'),
        DeclareLaunchArgument('namespace', default_value='',
                              description='namespace of the cell, e.g. /cell1'),
        DeclareLaunchArgument('trajectory_topic', default_value='joint_trajectory',
                              description='where the planner publishes and the simulator '
                              'listens, e.g. /joint_trajectory_controller/joint_trajectory'),
        DeclareLaunchArgument(
            'planner_config',
            default_value=PathJoinSubstitution(
                [FindPackageShare('bspline_pnp'), 'config', 'planner.yaml']),
            description='planner file (ROS parameter-file layout)'),
        DeclareLaunchArgument(
            'simulator_config',
            default_value=PathJoinSubstitution(
                [FindPackageShare('bspline_pnp'), 'config', 'simulator.yaml']),
            description='simulator file (ROS parameter-file layout)'),
        Node(package='bspline_pnp', executable='planner_node', name='planner_node',
             namespace=namespace, output='screen', remappings=remap,
             parameters=[{'config_file': planner_config,
                          'wait_for_subscribers': subscribers}]),
        DeclareLaunchArgument('record', default_value='false',
                              description='also record a bag with the recorder node'),
        DeclareLaunchArgument('bag', default_value='bspline_pnp_bag',
                              description='bag folder of the recorder (must not exist)'),
        Node(package='bspline_pnp', executable='simulator_node', name='simulator_node',
             namespace=namespace, output='screen', remappings=remap,
             parameters=[{'config_file': simulator_config}],
             condition=IfCondition(LaunchConfiguration('simulator'))),
        Node(package='bspline_pnp', executable='recorder_node', name='recorder_node',
             namespace=namespace, output='screen', remappings=remap,
             arguments=['--out', LaunchConfiguration('bag')],
             condition=IfCondition(LaunchConfiguration('record'))),
    ])
