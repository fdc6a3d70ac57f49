"""Launch the DCV crane system: plant_sim, observer and controller with one params file.

On a ROS 2 install::

    ros2 launch dcv_crane dcv.launch.py
    ros2 launch dcv_crane dcv.launch.py params_file:=/path/my.yaml namespace:=ship1 record:=true

Arguments:
    params_file  ROS parameter YAML (default: the installed params/dcv_paper.yaml)
    namespace    namespace of the three nodes (default: none)
    record       also run ``ros2 bag record`` of every topic to MCAP (default: false)
    bag          output directory of the recording (default: dcv_bag)

The controller is a managed (lifecycle) node; with ``controller.autostart: true`` (the
default) it configures and activates itself. Set it false in the params file to drive it
from a lifecycle manager (``ros2 lifecycle set /controller configure``, ``activate``).

Here (no ``launch`` package on PyPI) ``dcv-run`` starts the same three executables the way
``ros2 run`` does and records the run itself; ``test/test_launch.py`` checks that every
executable and file this launch file names exists in the install.
"""

from launch.actions import DeclareLaunchArgument, ExecuteProcess
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import LifecycleNode, Node
from launch_ros.substitutions import FindPackageShare

from launch import LaunchDescription

PACKAGE = "dcv_crane"
EXECUTABLES = ("plant_sim", "observer", "controller")
LIFECYCLE_NODES = ("controller",)
DEFAULT_PARAMS = ("params", "dcv_paper.yaml")


def generate_launch_description() -> LaunchDescription:
    """The three nodes on one params file; optional recording."""
    params_file = LaunchConfiguration("params_file")
    namespace = LaunchConfiguration("namespace")
    record = LaunchConfiguration("record")
    bag = LaunchConfiguration("bag")
    default_params = PathJoinSubstitution([FindPackageShare(PACKAGE), *DEFAULT_PARAMS])
    actions = [
        DeclareLaunchArgument("params_file", default_value=default_params),
        DeclareLaunchArgument("namespace", default_value=""),
        DeclareLaunchArgument("record", default_value="false"),
        DeclareLaunchArgument("bag", default_value="dcv_bag"),
    ]
    for exe in EXECUTABLES:
        # the controller is a managed (lifecycle) node; with controller.autostart (the
        # default) it configures and activates itself, else a lifecycle manager drives it
        kind = LifecycleNode if exe in LIFECYCLE_NODES else Node
        actions.append(
            kind(
                package=PACKAGE,
                executable=exe,
                name=exe,
                namespace=namespace,
                parameters=[params_file],
                output="screen",
            )
        )
    actions.append(
        ExecuteProcess(
            cmd=["ros2", "bag", "record", "--all", "--storage", "mcap", "--output", bag],
            condition=IfCondition(record),
            output="screen",
        )
    )
    return LaunchDescription(actions)
