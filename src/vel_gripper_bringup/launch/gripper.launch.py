"""ros2 launch front end of ``vel-gripper launch``: the driver and the sim from one YAML,
and the robot description.

    ros2 launch vel_gripper_bringup gripper.launch.py backend:=mock object:=plate_22g mode:=tip
    ros2 launch vel_gripper_bringup gripper.launch.py rviz:=true
    ros2 launch vel_gripper_bringup gripper.launch.py live:=true   # the live view on :8780

    ros2 launch vel_gripper_bringup gripper.launch.py gripper:="left_hand right_hand"

The arguments are the launcher's (``vel_gripper_bringup.launcher.ARGUMENTS``: config,
namespace, gripper, domain_id, backend, object, mode, autostart, disable, live, set), and
the YAML is read by the launcher's own loader, so a misspelt key or a bad value is refused
by both front ends alike. With several grippers (``gripper:=`` or the YAML's ``grippers:``)
each gets its nodes, its mode request and its robot_state_publisher in its own namespace,
with its frame prefix and on its own sim's clock (``<namespace>/clock``). Readiness is the
launcher's job; here ``ros2 service call`` waits for the driver's service itself, so the
mode request needs no fixed delay.

Three more arguments, of this file only (:data:`DESCRIPTION_ARGUMENTS`): ``description``
(default true) starts ``robot_state_publisher`` in the namespace with the URDF that
vel_gripper_description renders for the sim's ``opening_m`` and ``frame_prefix``;
``geometry`` renders it for a calibrated finger instead of the placeholder; ``rviz``
(default false) starts RViz (once) with vel_gripper_description's ``rviz/gripper.rviz``.
Both use the sim's clock when the sim runs; RViz beside several grippers the wall clock.
``robot_state_publisher`` and RViz exist only on a full ROS install, so the pip launcher
has no such options.

Needs launch_ros, i.e. a full ROS 2 Jazzy install (apt or the docker image); a pip
install uses ``vel-gripper launch`` instead.
"""

from pathlib import Path

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import (
    DeclareLaunchArgument,
    ExecuteProcess,
    OpaqueFunction,
    SetEnvironmentVariable,
)
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from vel_gripper_bringup.launcher import ARGUMENTS, LaunchConfig, config_from_options
from vel_gripper_common.layout import DEFAULT_OPENING_M
from vel_gripper_common.names import CLOCK_TOPIC, SET_TIP_MODE_SERVICE, SIM_NODE, service_path
from vel_gripper_description import description_params, load_model, render_urdf

#: The description's arguments: (name, default, choices, help). Not the launcher's: the
#: venv has neither robot_state_publisher nor RViz (tests/integration/test_ros_native.py).
DESCRIPTION_ARGUMENTS = (
    ("description", "true", ("true", "false"), "start robot_state_publisher with the URDF"),
    (
        "geometry",
        "",
        None,
        "finger geometry or calibration file for the URDF (default: the "
        "model's placeholder finger, which the sim runs)",
    ),
    ("rviz", "false", ("true", "false"), "start RViz with vel_gripper_description's config"),
)
#: RViz config in vel_gripper_description's share/ (installed by its setup.py).
RVIZ_CONFIG = ("rviz", "gripper.rviz")


def _description_actions(context, config: LaunchConfig):
    """robot_state_publisher with the URDF for the sim's opening and frame prefix, on the
    sim's clock (``/clock`` remapped to the sim's ``clock_topic``)."""
    if LaunchConfiguration("description").perform(context) != "true":
        return []
    sim = next((spec for spec in config.nodes if spec.name == SIM_NODE), None)
    sim_clock = sim is not None and sim.enabled
    sim_parameters = sim.parameters if sim is not None else {}
    geometry = LaunchConfiguration("geometry").perform(context)
    # The URDF's links carry the prefix (so that an SRDF or a MoveIt config can name
    # them); robot_state_publisher's own frame_prefix stays empty, or they would get two.
    params = description_params(
        load_model(geometry) if geometry else None,
        float(sim_parameters.get("opening_m", DEFAULT_OPENING_M)),
        str(sim_parameters.get("frame_prefix", "")),
    )
    clock = service_path(config.namespace, str(sim_parameters.get("clock_topic", CLOCK_TOPIC)))
    return [
        Node(
            package="robot_state_publisher",
            executable="robot_state_publisher",
            namespace=config.namespace,
            parameters=[
                {
                    "robot_description": render_urdf(params),
                    "frame_prefix": "",
                    "use_sim_time": sim_clock,
                }
            ],
            remappings=[(CLOCK_TOPIC, clock)] if clock != CLOCK_TOPIC else [],
            output="screen",
        )
    ]


def _rviz_actions(context, grippers):
    """RViz behind ``rviz:=true``, once: on the sim's clock with one gripper; on the wall
    clock with several (each sim has its own clock; the displays use message stamps)."""
    if LaunchConfiguration("rviz").perform(context) != "true":
        return []
    (_, first), *others = grippers
    sim = next((spec for spec in first.nodes if spec.name == SIM_NODE), None)
    sim_clock = not others and sim is not None and sim.enabled
    share = Path(get_package_share_directory("vel_gripper_description"))
    return [
        Node(
            package="rviz2",
            executable="rviz2",
            arguments=["-d", str(share.joinpath(*RVIZ_CONFIG))],
            parameters=[{"use_sim_time": sim_clock}],
            output="screen",
        )
    ]


def _gripper_actions(context, config: LaunchConfig, mode: str):
    """One gripper's nodes in its namespace, its mode request and its description."""
    actions = []
    for spec in config.nodes:
        if not spec.enabled:
            continue
        parameters = [str(spec.params_file)] if spec.params_file else []
        actions.append(
            Node(
                package=spec.module,
                executable=spec.executable,
                name=spec.name,
                namespace=config.namespace,
                parameters=[*parameters, spec.parameters],
                output="screen",
                emulate_tty=True,
            )
        )
    if mode:
        request = f"{{data: {'true' if mode == 'tip' else 'false'}}}"
        service = service_path(config.namespace, SET_TIP_MODE_SERVICE)
        actions.append(
            ExecuteProcess(
                cmd=["ros2", "service", "call", service, "std_srvs/srv/SetBool", request],
                output="screen",
            )
        )
    return [*actions, *_description_actions(context, config)]


def _actions(context):
    options = {arg.name: LaunchConfiguration(arg.name).perform(context) for arg in ARGUMENTS}
    config = config_from_options(options)
    actions = []
    if config.ros_domain_id is not None:
        actions.append(SetEnvironmentVariable("ROS_DOMAIN_ID", str(config.ros_domain_id)))
    grippers = config.gripper_configs()  # one, or each of gripper:= / the YAML's grippers:
    for _, gripper in grippers:
        actions += _gripper_actions(context, gripper, options["mode"])
    return [*actions, *_rviz_actions(context, grippers)]


def generate_launch_description():
    arguments = [
        DeclareLaunchArgument(
            arg.name,
            default_value="",
            description=f"{arg.help} (empty: the config decides)",
            choices=arg.launch_choices(),
        )
        for arg in ARGUMENTS
    ]
    arguments += [
        DeclareLaunchArgument(
            name,
            default_value=default,
            description=text,
            choices=None if choices is None else list(choices),
        )
        for name, default, choices, text in DESCRIPTION_ARGUMENTS
    ]
    return LaunchDescription([*arguments, OpaqueFunction(function=_actions)])
