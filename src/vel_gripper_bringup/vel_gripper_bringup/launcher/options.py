"""The launch options of both front ends (``vel-gripper launch`` and ``gripper.launch.py``)
and the command line that runs them.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

from vel_gripper_bringup.launcher.board import add_board_argument, board_for
from vel_gripper_bringup.launcher.config import DEFAULT_CONFIG, LIVE, LaunchConfig, LaunchError
from vel_gripper_bringup.launcher.supervisor import run
from vel_gripper_common.modes import GripperMode
from vel_gripper_common.process import catch_stop_signals


@dataclass(frozen=True)
class Argument:
    """One launch option, offered as ``--name`` here and as ``name:=`` by the launch file.

    ``choices`` are plain words (never enum members): argparse and ``ros2 launch`` print
    them to the user, and the launch file compares them with string values.
    """

    name: str
    help: str
    choices: tuple[str, ...] | None = None

    def launch_choices(self) -> list[str] | None:
        """The choices for ``DeclareLaunchArgument``, whose default "" (unset: the config
        decides) must be one of them (upstream's declare_launch_argument.py)."""
        return None if self.choices is None else ["", *self.choices]


#: The launch options of both front ends; "" (the default) keeps the config's value.
ARGUMENTS = (
    Argument("config", "launch YAML (default: the installed config/gripper.yaml)"),
    Argument("namespace", "namespace (default: the config's)"),
    Argument(
        "gripper",
        "launch several grippers: NAME runs the nodes in /NAME<namespace> with TF frames "
        "under NAME_ (repeat --gripper; space-separated as gripper:=); the config's "
        "grippers: entry of that name supplies its settings",
    ),
    Argument("domain_id", "ROS_DOMAIN_ID (default: the config's, else inherited)"),
    Argument("backend", "the driver's hardware backend, e.g. mock or serial"),
    Argument("object", "the sim's object spec: a preset name or a YAML mapping"),
    Argument(
        "mode", "mode to set once the driver is up", choices=tuple(m.value for m in GripperMode)
    ),
    Argument(
        "autostart",
        "true (default): the managed driver comes up active; false: it stays unconfigured "
        "until a lifecycle change_state (configure, activate)",
        choices=("true", "false"),
    ),
    Argument("disable", "comma-separated nodes not to start, e.g. sim or left_hand:sim"),
    Argument(
        "live",
        "true: start the live view too (vel_gripper_live: the page on http://localhost:8780/, "
        "the Foxglove WebSocket on 8765; --set live.host=0.0.0.0 exposes both, unauthenticated)",
        choices=("true", "false"),
    ),
    Argument(
        "set",
        "NODE.PARAM=VALUE overrides, GRIPPER:NODE.PARAM=VALUE for one gripper "
        "(repeat --set; space-separated as set:=)",
    ),
)
#: Shorthand options: each sets one node parameter.
_SHORTHANDS = {"backend": "driver.backend", "object": "sim.object", "autostart": "driver.autostart"}
#: Options that are a plain flag here (``--live``) and ``name:=true`` in the launch file.
_FLAGS = {"live"}
#: Options given once per value (``--set A --set B``; ``set:="A B"`` in the launch file).
_REPEATED = {"set": "NODE.PARAM=VALUE", "gripper": "NAME"}


def _words(value: Any) -> list[str]:
    """A repeated option's values: a list, or one space-separated string (a launch arg)."""
    return list(value.split() if isinstance(value, str) else value or [])


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of :data:`ARGUMENTS`, for ``vel-gripper launch``."""
    for arg in ARGUMENTS:
        flag = f"--{arg.name.replace('_', '-')}"
        if arg.name in _REPEATED:
            parser.add_argument(
                flag, action="append", default=[], metavar=_REPEATED[arg.name], help=arg.help
            )
        elif arg.name in _FLAGS:
            parser.add_argument(flag, action="store_const", const="true", default="", help=arg.help)
        else:
            parser.add_argument(flag, default="", choices=arg.choices, help=arg.help)
    parser.add_argument("--no-sim", action="store_true", help="shorthand for --disable sim")


def config_from_options(options: dict[str, Any]) -> LaunchConfig:
    """The config that :data:`ARGUMENTS` values select; LaunchError naming a bad one.

    ``options`` maps argument names to strings ("" for unset); ``set`` and ``gripper`` may
    be a list or one space-separated string (as a launch argument is).
    """
    for arg in ARGUMENTS:
        value = options.get(arg.name)
        if arg.choices and value not in (None, "", *arg.choices):
            raise LaunchError(f"{arg.name} {value!r} is not one of {', '.join(arg.choices)}")
    overrides = _words(options.get("set"))
    for name, target in _SHORTHANDS.items():
        if options.get(name):
            overrides.append(f"{target}={options[name]}")
    grippers = _words(options.get("gripper")) or None
    config = LaunchConfig.load(options.get("config") or DEFAULT_CONFIG, overrides, grippers)
    if options.get("live"):
        live = options["live"] == "true"
        config = replace(
            config,
            nodes=tuple(replace(s, enabled=live) if s.name == LIVE else s for s in config.nodes),
        )
    disabled = {n.strip() for n in str(options.get("disable") or "").split(",") if n.strip()}
    everywhere = set()
    per_gripper: dict[str, set[str]] = {}
    for item in disabled:
        gripper, colon, name = item.rpartition(":")
        config.node(name)  # LaunchError naming an unknown node
        if not colon:
            everywhere.add(name)
        elif gripper in {g.name for g in config.grippers}:
            per_gripper.setdefault(gripper, set()).add(name)
        else:
            raise LaunchError(f"disable {item!r} names unknown gripper {gripper!r}")
    domain = options.get("domain_id")
    if domain not in (None, ""):
        try:
            domain_id: int | None = int(domain)
        except ValueError:
            raise LaunchError(f"domain_id {domain!r} is not an integer") from None
    else:
        domain_id = config.ros_domain_id
    result = LaunchConfig(
        options.get("namespace") or config.namespace,
        tuple(replace(s, enabled=False) if s.name in everywhere else s for s in config.nodes),
        domain_id,
        config.ready_timeout_s,
        tuple(
            replace(g, disabled=g.disabled | per_gripper.get(g.name, set()))
            for g in config.grippers
        ),
    )
    result.gripper_configs()  # LaunchError: a namespace or prefix shared by two
    return result


def config_from_args(args: argparse.Namespace) -> LaunchConfig:
    options = {arg.name: getattr(args, arg.name) for arg in ARGUMENTS}
    if args.no_sim:
        options["disable"] = ",".join(filter(None, [options["disable"], "sim"]))
    return config_from_options(options)


def main(argv: Sequence[str] | None = None) -> int:
    catch_stop_signals()
    parser = argparse.ArgumentParser(prog="vel-gripper launch", description=__doc__.split("\n")[0])
    add_arguments(parser)
    add_board_argument(parser)
    args = parser.parse_args(argv)
    try:
        with board_for(args):
            return run(config_from_args(args), mode=args.mode or None)
    except LaunchError as exc:
        print(f"launch: {exc}", file=sys.stderr)
        return 2
