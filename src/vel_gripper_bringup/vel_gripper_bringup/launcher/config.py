"""The launch config: its YAML schema, node specs, readiness specs and the gripper set."""

from __future__ import annotations

import importlib
import re
import sys
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import yaml

from vel_gripper_common.lock import Lock, check_n_folds
from vel_gripper_common.modes import DEFAULT_N_FOLDS
from vel_gripper_common.names import DRIVER_NODE, SIM_NODE

#: Default readiness timeout; the config may override it.
READY_TIMEOUT_S = 30.0
#: A managed node's readiness (``ready.lifecycle``): the state it must report. Its
#: ``autostart`` parameter false (``--autostart false``) leaves it unconfigured, and
#: then that is the state to wait for.
AUTOSTART = "autostart"
UNCONFIGURED = "unconfigured"
LIFECYCLE_READY = ("active", UNCONFIGURED)


def package_share(package: str) -> Path:
    """The share folder of ``package``: its source folder, the ament index, or the prefix.

    An editable (pip) install runs from the source tree, where ``src/<package>/config``
    sits next to the Python package; a colcon/ROS install has the ament index; a plain
    pip install keeps data files under the interpreter's prefix.
    """
    try:
        module = importlib.import_module(package)
    except ImportError:
        module = None
    if module is not None and module.__file__:
        source = Path(module.__file__).resolve().parent.parent
        if (source / "package.xml").is_file():
            return source
    try:
        from ament_index_python.packages import get_package_share_directory  # noqa: PLC0415

        return Path(get_package_share_directory(package))
    except (ImportError, LookupError, ValueError, OSError):  # OSError: no AMENT_PREFIX_PATH
        return Path(sys.prefix) / "share" / package


def resolve_path(text: str, base: Path) -> Path:
    """A config path: ``$(find-pkg-share PKG)/...`` (as in ROS launch files) or relative to base."""
    match = _FIND_PKG_SHARE.fullmatch(text)
    if match:
        return package_share(match["package"]) / (match["rest"] or "").lstrip("/")
    return (base / text).resolve()


_FIND_PKG_SHARE = re.compile(r"\$\(find-pkg-share (?P<package>[A-Za-z0-9_]+)\)(?P<rest>/.*)?")
DEFAULT_CONFIG = package_share("vel_gripper_bringup") / "config" / "gripper.yaml"
_NODE_KEYS = {"module", "executable", "params_file", "parameters", "ready", "enabled"}
_READY_KEYS = {"services", "topics", "actions", "first_message", "heard_from", "lifecycle"}
#: The services an rclpy/rclcpp action server offers (hidden, under ``<action>/_action/``);
#: ActionClient.wait_for_server waits for these too.
ACTION_SERVICES = ("send_goal", "cancel_goal", "get_result")
_TOP_KEYS = {"namespace", "ros_domain_id", "ready_timeout_s", "nodes", "grippers", "gripper"}
#: The config's ``gripper:`` block and ``--set gripper.NAME=value``: the gripper itself,
#: stated once. Each value goes to every node whose module declares that parameter (below),
#: so that no two nodes can disagree on the fold count, the tip preset or the cap.
GRIPPER_BLOCK = "gripper"
#: Which of the block's parameters each node module declares
#: (tests/unit/test_bringup_launcher.py checks this against the nodes' parameter tables).
GRIPPER_PARAMETERS: dict[str, tuple[str, ...]] = {
    "vel_gripper_driver": ("n_folds", "tip_free_folds", "max_pressure_kpa"),
    "vel_gripper_sim": ("tip_free_folds",),
    "vel_gripper_controller": ("tip_free_folds", "max_pressure_kpa"),
}
GRIPPER_KEYS = ("n_folds", "tip_free_folds", "max_pressure_kpa")
_GRIPPER_KEYS = {"name", "namespace", "frame_prefix", "parameters", "disable"}
#: A gripper's name: one ROS name token (it becomes a namespace level and a frame prefix).
_GRIPPER_NAME = re.compile(r"[A-Za-z][A-Za-z0-9_]*")
#: Where each sim of several grippers publishes its clock (relative: ``<namespace>/clock``).
#: The sims start and reset independently, so their times are unrelated; on one ``/clock``
#: they would interleave, and every ``use_sim_time`` subscriber would see time jump back.
GRIPPER_CLOCK_TOPIC = "clock"


#: The live view's node (vel_gripper_live; off unless ``--live``). Beside several grippers
#: each gripper's gets its own ports: the config's, plus the gripper's index.
LIVE = "live"
LIVE_PORTS = ("port", "ws_port")


class LaunchError(RuntimeError):
    """The config is invalid, a node failed to start, or it never became ready."""


@dataclass(frozen=True)
class Readiness:
    """What must exist, relative to the namespace, before a node counts as ready."""

    services: tuple[str, ...] = ()
    topics: tuple[str, ...] = ()
    first_message: str | None = None  # a topic whose first message must arrive
    actions: tuple[str, ...] = ()  # action servers: their _action/send_goal etc. services
    # (other node, diagnostic key): while that node runs too, this node's /diagnostics
    # status must report the key above 0. The graph shows a publisher and a subscriber
    # long before DDS has matched them; a counter of messages received proves the link.
    heard_from: tuple[tuple[str, str], ...] = ()
    # A managed node: ready once in this lifecycle state ("active"; "unconfigured" when
    # its autostart parameter is false); None for a plain node.
    lifecycle: str | None = None


@dataclass(frozen=True)
class NodeSpec:
    name: str
    module: str  # run as ``python -m module``; also the ROS package name
    executable: str  # the console script for ``ros2 run`` / ``ros2 launch``
    params_file: Path | None = None
    parameters: dict[str, Any] = field(default_factory=dict)
    ready: Readiness = Readiness()
    enabled: bool = True

    def command(self, namespace: str) -> list[str]:
        """The node's command line."""
        cmd = [sys.executable, "-m", self.module, "--ros-args"]
        cmd += ["-r", f"__ns:={namespace}", "-r", f"__node:={self.name}"]
        if self.params_file is not None:
            cmd += ["--params-file", str(self.params_file)]
        for key, value in self.parameters.items():
            cmd += ["-p", f"{key}:={_ros_arg_value(value)}"]
        return cmd


def _ros_arg_value(value: Any) -> str:
    """Render a YAML value for ``-p name:=value`` (which is parsed as YAML again)."""
    return yaml.safe_dump(value, default_flow_style=True).strip().removesuffix("...").strip()


@dataclass(frozen=True)
class GripperSpec:
    """One of several grippers: its nodes (the config's) in a namespace of its own.

    ``namespace`` None: ``/<name><the config's namespace>`` (``/left_hand/vel_gripper``);
    ``frame_prefix`` None: ``<name>_``. ``parameters`` maps a node to its overrides for this
    gripper; ``disabled`` names nodes this gripper does not start."""

    name: str
    namespace: str | None = None
    frame_prefix: str | None = None
    parameters: dict[str, dict[str, Any]] = field(default_factory=dict)
    disabled: frozenset[str] = frozenset()

    def resolved_namespace(self, base: str) -> str:
        if self.namespace is not None:
            return self.namespace
        return f"/{self.name}{base}".rstrip("/")

    def resolved_frame_prefix(self) -> str:
        return f"{self.name}_" if self.frame_prefix is None else self.frame_prefix


@dataclass(frozen=True)
class LaunchConfig:
    """One gripper's nodes in ``namespace``; or, with ``grippers``, those nodes once per
    gripper, each in its own namespace (:meth:`gripper_configs`)."""

    namespace: str
    nodes: tuple[NodeSpec, ...]
    ros_domain_id: int | None = None
    ready_timeout_s: float = READY_TIMEOUT_S
    grippers: tuple[GripperSpec, ...] = ()

    @classmethod
    def load(
        cls,
        path: str | Path = DEFAULT_CONFIG,
        overrides: Sequence[str] = (),
        grippers: Sequence[str] | None = None,
    ) -> LaunchConfig:
        """Read a launch config; ``overrides`` are ``node.param=value`` strings (every
        gripper) or ``gripper:node.param=value`` (that one); ``grippers`` selects grippers
        by name: the config's ``grippers:`` entry of that name, else one with the defaults
        (None: the config's list; empty, and the config has none: one gripper)."""
        path = Path(path)
        try:
            doc = yaml.safe_load(path.read_text())
        except (OSError, yaml.YAMLError) as exc:
            raise LaunchError(f"cannot read launch config {path}: {exc}") from exc
        if not isinstance(doc, dict):
            raise LaunchError(f"{path}: expected a mapping at the top level")
        _check_keys(doc, _TOP_KEYS, str(path))
        namespace = str(doc.get("namespace", "/vel_gripper"))
        if not namespace.startswith("/"):
            raise LaunchError(f"{path}: namespace {namespace!r} must be absolute (start with /)")
        nodes_doc = doc.get("nodes")
        if not isinstance(nodes_doc, dict) or not nodes_doc:
            raise LaunchError(f"{path}: 'nodes' must map node names to their settings")
        known = {g.name: g for g in _gripper_specs(doc.get("grippers"), set(nodes_doc), path)}
        selected = list(known.values()) if grippers is None else []
        for name in grippers or ():
            _check_gripper_name(name, "gripper")
            selected.append(known.get(name, GripperSpec(name)))
        extra: dict[str, dict[str, Any]] = {}
        per_gripper: dict[str, dict[str, dict[str, Any]]] = {}
        block = dict(_gripper_block(doc.get(GRIPPER_BLOCK), str(path)))
        for item in overrides:
            key, sep, raw = item.partition("=")
            gripper, colon, key = key.rpartition(":")
            node, dot, param = key.partition(".")
            if not (sep and dot and param) or (colon and not gripper):
                raise LaunchError(
                    f"override {item!r} is not of the form node.param=value "
                    "(or gripper:node.param=value)"
                )
            if node == GRIPPER_BLOCK and not colon:  # the gripper itself: every node
                block[param] = yaml.safe_load(raw)
                continue
            if node not in nodes_doc:
                raise LaunchError(f"override {item!r} names unknown node {node!r}")
            if colon and gripper not in {g.name for g in selected}:
                raise LaunchError(
                    f"override {item!r} names unknown gripper {gripper!r}; launched: "
                    f"{sorted(g.name for g in selected) or 'none (one gripper)'}"
                )
            target = per_gripper.setdefault(gripper, {}) if colon else extra
            target.setdefault(node, {})[param] = yaml.safe_load(raw)
        selected = [
            replace(g, parameters=_merge(g.parameters, per_gripper.get(g.name, {})))
            for g in selected
        ]
        block = _gripper_block(block, "the gripper block with its --set")
        nodes = tuple(
            _node_spec(name, spec, path.parent, extra.get(name, {}), block)
            for name, spec in nodes_doc.items()
        )
        domain = doc.get("ros_domain_id")
        if domain is not None and not (isinstance(domain, int) and 0 <= domain <= 232):
            raise LaunchError(f"{path}: ros_domain_id {domain!r} must be an int in [0, 232]")
        timeout = float(doc.get("ready_timeout_s", READY_TIMEOUT_S))
        if not timeout > 0.0:
            raise LaunchError(f"{path}: ready_timeout_s {timeout!r} must be > 0")
        config = cls(namespace.rstrip("/") or "/", nodes, domain, timeout, tuple(selected))
        config.gripper_configs()  # LaunchError on two grippers sharing a name
        return config

    def node(self, name: str) -> NodeSpec:
        for spec in self.nodes:
            if spec.name == name:
                return spec
        raise LaunchError(f"no node {name!r} in the launch config")

    def gripper_configs(self) -> tuple[tuple[str, LaunchConfig], ...]:
        """(gripper name, its own one-gripper config) for each gripper; ``(("", self),)``
        without ``grippers``. Each gripper's sim and driver get its frame prefix, and its
        sim publishes its clock on ``<namespace>/clock`` (:data:`GRIPPER_CLOCK_TOPIC`);
        then its ``parameters`` apply. LaunchError if two share a namespace or a prefix."""
        if not self.grippers:
            return (("", self),)
        out = []
        live = next((spec.parameters for spec in self.nodes if spec.name == LIVE), {})
        for index, gripper in enumerate(self.grippers):
            defaults: dict[str, dict[str, Any]] = {
                SIM_NODE: {
                    "frame_prefix": gripper.resolved_frame_prefix(),
                    "clock_topic": GRIPPER_CLOCK_TOPIC,
                },
                DRIVER_NODE: {"frame_prefix": gripper.resolved_frame_prefix()},
                LIVE: {k: int(live[k]) + index for k in LIVE_PORTS if int(live.get(k, 0))},
            }
            own = _merge(defaults, gripper.parameters)
            nodes = tuple(
                replace(
                    spec,
                    parameters={**spec.parameters, **own.get(spec.name, {})},
                    enabled=spec.enabled and spec.name not in gripper.disabled,
                )
                for spec in self.nodes
            )
            namespace = gripper.resolved_namespace(self.namespace)
            one = LaunchConfig(namespace, nodes, self.ros_domain_id, self.ready_timeout_s)
            out.append((gripper.name, one))
        for what, key in (
            ("name", lambda item: item[0]),
            ("namespace", lambda item: item[1].namespace),
            ("frame prefix", lambda item: _frame_prefix(item[1])),
        ):
            seen: dict[str, str] = {}
            for item in out:
                value = key(item)
                if value in seen:
                    raise LaunchError(
                        f"grippers {seen[value]!r} and {item[0]!r} share the {what} "
                        f"{value!r}; each gripper needs its own"
                    )
                seen[value] = item[0]
        return tuple(out)


def _frame_prefix(config: LaunchConfig) -> str:
    """The TF frame prefix of a one-gripper config: its sim's (else its driver's)."""
    for name in (SIM_NODE, DRIVER_NODE):
        for spec in config.nodes:
            if spec.name == name and "frame_prefix" in spec.parameters:
                return str(spec.parameters["frame_prefix"])
    return ""


def _merge(
    base: dict[str, dict[str, Any]], top: dict[str, dict[str, Any]]
) -> dict[str, dict[str, Any]]:
    """Per-node parameter mappings, ``top``'s values over ``base``'s."""
    return {n: {**base.get(n, {}), **top.get(n, {})} for n in {*base, *top}}


def _check_gripper_name(name: str, where: str) -> None:
    if not isinstance(name, str) or not _GRIPPER_NAME.fullmatch(name):
        raise LaunchError(
            f"{where}: gripper name {name!r} must be a ROS name token "
            "(a letter, then letters, digits, _), e.g. left_hand"
        )


def _gripper_specs(doc: Any, nodes: set[str], path: Path) -> list[GripperSpec]:
    """The ``grippers:`` list: each a mapping with a name (and optional namespace,
    frame_prefix, per-node parameters, nodes to disable)."""
    if doc is None:
        return []
    if not isinstance(doc, list):
        raise LaunchError(f"{path}: 'grippers' must be a list of mappings with a 'name'")
    specs: list[GripperSpec] = []
    for i, item in enumerate(doc):
        where = f"{path}: grippers[{i}]"
        if not isinstance(item, dict) or "name" not in item:
            raise LaunchError(f"{where}: needs at least 'name'")
        _check_keys(item, _GRIPPER_KEYS, where)
        name = item["name"]
        _check_gripper_name(name, where)
        if any(spec.name == name for spec in specs):
            raise LaunchError(f"{where}: grippers share the name {name!r}; each needs its own")
        namespace = item.get("namespace")
        if namespace is not None and not str(namespace).startswith("/"):
            raise LaunchError(f"{where}: namespace {namespace!r} must be absolute (start with /)")
        parameters = item.get("parameters") or {}
        if not isinstance(parameters, dict) or not all(
            isinstance(v, dict) for v in parameters.values()
        ):
            raise LaunchError(f"{where}: 'parameters' must map node names to parameter mappings")
        disable = item.get("disable") or []
        if not isinstance(disable, list):
            raise LaunchError(f"{where}: 'disable' must be a list of node names")
        for node in [*parameters, *disable]:
            if node not in nodes:
                raise LaunchError(f"{where}: unknown node {node!r}; nodes: {sorted(nodes)}")
        prefix = item.get("frame_prefix")
        specs.append(
            GripperSpec(
                name,
                None if namespace is None else str(namespace).rstrip("/"),
                None if prefix is None else str(prefix),
                {n: dict(v) for n, v in parameters.items()},
                frozenset(disable),
            )
        )
    return specs


def _check_keys(doc: dict[str, Any], allowed: set[str], where: str) -> None:
    unknown = set(doc) - allowed
    if unknown:
        raise LaunchError(f"{where}: unknown keys {sorted(unknown)}; allowed: {sorted(allowed)}")


def _gripper_block(doc: Any, where: str) -> dict[str, Any]:
    """The ``gripper:`` block, checked: known keys, and a tip preset the fold count allows."""
    if doc is None:
        return {}
    if not isinstance(doc, dict):
        raise LaunchError(f"{where}: 'gripper' must map {', '.join(GRIPPER_KEYS)} to values")
    _check_keys(doc, set(GRIPPER_KEYS), f"{where} gripper")
    n_folds = doc.get("n_folds", DEFAULT_N_FOLDS)
    reason = check_n_folds(n_folds)
    if reason is None and "tip_free_folds" in doc:
        reason = Lock.check(n_folds, doc["tip_free_folds"], "tip_free_folds")
    cap = doc.get("max_pressure_kpa", 1.0)
    if reason is None and (isinstance(cap, bool) or not isinstance(cap, int | float) or cap <= 0):
        reason = f"max_pressure_kpa {cap!r} must be a number > 0 (kPa)"
    if reason:
        raise LaunchError(f"{where} gripper: {reason}")
    return dict(doc)


def _node_spec(
    name: str, spec: Any, base: Path, extra: dict[str, Any], gripper: dict[str, Any]
) -> NodeSpec:
    """``gripper``: the gripper block, given to the node where its module declares the
    parameter; the node's own ``parameters`` may not restate it (no copy to disagree);
    ``extra`` (``--set node.param=value``) is applied last."""
    where = f"node {name!r}"
    if not isinstance(spec, dict) or "module" not in spec:
        raise LaunchError(f"{where}: needs at least 'module'")
    _check_keys(spec, _NODE_KEYS, where)
    restated = sorted(set(spec.get("parameters") or {}) & set(GRIPPER_KEYS))
    if restated:
        raise LaunchError(
            f"{where} parameters: {', '.join(restated)} belong to the gripper: set them in "
            f"the config's 'gripper:' block (or --set gripper.NAME=value), which every node "
            "that declares them gets"
        )
    params_file = None
    if spec.get("params_file"):
        params_file = resolve_path(str(spec["params_file"]), base)
        if not params_file.is_file():
            raise LaunchError(f"{where}: params_file {params_file} does not exist")
    ready_doc = spec.get("ready") or {}
    _check_keys(ready_doc, _READY_KEYS, f"{where} ready")
    heard_from = ready_doc.get("heard_from") or {}
    if not isinstance(heard_from, dict) or not all(
        isinstance(k, str) and isinstance(v, str) for k, v in heard_from.items()
    ):
        raise LaunchError(
            f"{where} ready.heard_from: {heard_from!r} must map a node name to a "
            f"diagnostic key, e.g. {{driver: pressure_readings}}"
        )
    lifecycle = ready_doc.get("lifecycle")
    if lifecycle not in (None, *LIFECYCLE_READY):
        raise LaunchError(
            f"{where} ready.lifecycle: {lifecycle!r} is not one of {', '.join(LIFECYCLE_READY)}"
        )
    declared = GRIPPER_PARAMETERS.get(str(spec["module"]), ())
    shared = {key: value for key, value in gripper.items() if key in declared}
    parameters = {**shared, **(spec.get("parameters") or {}), **extra}
    if lifecycle and parameters.get(AUTOSTART) is False:
        lifecycle = UNCONFIGURED  # left for the user to configure (--autostart false)
    ready = Readiness(
        tuple(ready_doc.get("services", ())),
        tuple(ready_doc.get("topics", ())),
        ready_doc.get("first_message"),
        tuple(ready_doc.get("actions", ())),
        tuple(heard_from.items()),
        lifecycle,
    )
    return NodeSpec(
        name,
        str(spec["module"]),
        str(spec.get("executable", name)),
        params_file,
        parameters,
        ready,
        bool(spec.get("enabled", True)),
    )
