"""Upstream ``launch`` and ``launch_ros`` rules, as a stand-in that runs launch files here.

Neither package is on PyPI, so the launch files cannot be run by the real ``ros2 launch`` in
the venv. This module provides the classes they import, and each class applies the checks
its upstream constructor and ``execute`` apply, no more and no fewer, except where a rule
is marked *stricter* (and says why). Each rule names the upstream source it follows:

- ``DECLARE``: ros2/launch ``launch/launch/actions/declare_launch_argument.py``;
- ``NODE``: ros2/launch_ros ``launch_ros/launch_ros/actions/node.py``;
- ``NORMALIZE``: ros2/launch_ros ``launch_ros/launch_ros/utilities/normalize_parameters.py``;
- ``SUBSTITUTIONS``: ros2/launch ``launch/launch/some_substitutions_type.py`` and
  ``launch/launch/substitutions/launch_configuration.py``;
- ``EXECUTE``: ros2/launch ``launch/launch/actions/execute_process.py`` and
  ``execute_local.py`` (the keyword arguments a process action takes).

A launch file is loaded with :func:`load` and run with :func:`run`, which executes every
action the way the launch service visits them (arguments first, then opaque functions and
the actions they return) and returns the actions it executed.
"""

from __future__ import annotations

import importlib.util
import pathlib
import sys
import types
from collections.abc import Callable, Iterable, Mapping, Sequence
from typing import Any

import yaml
from rclpy.validate_namespace import validate_namespace
from rclpy.validate_node_name import validate_node_name


class LaunchRuleError(RuntimeError):
    """A launch file broke an upstream rule; the message names the rule's source."""

    def __init__(self, source: str, message: str) -> None:
        super().__init__(f"{message} [{source}]")
        self.source = source


DECLARE = "declare_launch_argument.py"
NODE = "launch_ros/actions/node.py"
NORMALIZE = "launch_ros/utilities/normalize_parameters.py"
SUBSTITUTIONS = "some_substitutions_type.py / launch_configuration.py"
EXECUTE = "execute_process.py / execute_local.py"
#: ExecuteProcess's and ExecuteLocal's keyword arguments (EXECUTE); anything else is a TypeError.
PROCESS_KWARGS = frozenset(
    {
        "name",
        "cwd",
        "env",
        "additional_env",
        "shell",
        "sigterm_timeout",
        "sigkill_timeout",
        "emulate_tty",
        "output",
        "output_format",
        "log_cmd",
        "cached_output",
        "on_exit",
        "respawn",
        "respawn_delay",
        "respawn_max_retries",
        "prefix",
    }
)


class Context:
    """The launch context: launch configurations (the arguments) and the environment."""

    def __init__(self, arguments: Mapping[str, str]) -> None:
        self.launch_configurations: dict[str, str] = dict(arguments)
        self.environment: dict[str, str] = {}


class Substitution:
    def perform(self, context: Context) -> str:
        raise NotImplementedError


class TextSubstitution(Substitution):
    def __init__(self, *, text: str) -> None:
        self.text = text

    def perform(self, context: Context) -> str:
        return self.text


class LaunchConfiguration(Substitution):
    """SUBSTITUTIONS: performing an unset configuration is a SubstitutionFailure."""

    def __init__(self, variable_name: str, *, default: Any = None) -> None:
        self.variable_name = variable_name
        self.default = default

    def perform(self, context: Context) -> str:
        if self.variable_name in context.launch_configurations:
            return context.launch_configurations[self.variable_name]
        if self.default is not None:
            return perform(context, self.default)
        raise LaunchRuleError(
            SUBSTITUTIONS, f"launch configuration '{self.variable_name}' does not exist"
        )


def _check_substitutions(value: Any, what: str, source: str = SUBSTITUTIONS) -> None:
    """SomeSubstitutionsType: a str, a Substitution, or a sequence of those."""
    if isinstance(value, str | Substitution):
        return
    if isinstance(value, Sequence) and all(isinstance(v, str | Substitution) for v in value):
        return
    raise LaunchRuleError(source, f"{what} {value!r} is not a str, Substitution or list of them")


def perform(context: Context, value: Any) -> str:
    """perform_substitutions: a str, a Substitution or a list of them, joined."""
    _check_substitutions(value, "value")
    if isinstance(value, str):
        return value
    if isinstance(value, Substitution):
        return value.perform(context)
    return "".join(perform(context, v) for v in value)


class Action:
    def execute(self, context: Context) -> list[Action] | None:
        return None


class DeclareLaunchArgument(Action):
    """DECLARE: ``__init__`` refuses empty choices and a plain default outside them;
    ``execute`` refuses a value outside them."""

    def __init__(
        self,
        name: str,
        *,
        default_value: Any = None,
        description: str | None = None,
        choices: Sequence[str] | None = None,
        **kwargs: Any,
    ) -> None:
        if not isinstance(name, str):
            raise LaunchRuleError(DECLARE, f"argument name {name!r} is not Text")
        if default_value is not None:
            _check_substitutions(default_value, f"default_value of {name!r}", DECLARE)
        if choices is not None:
            if len(choices) == 0:
                raise LaunchRuleError(DECLARE, "Provided choices arg is empty.")
            if (
                default_value is not None
                and not isinstance(default_value, Substitution | list)
                and default_value not in choices
            ):
                raise LaunchRuleError(
                    DECLARE,
                    f'Provided default_value "{default_value}" is not in provided choices '
                    f'"{choices}".',
                )
            # Stricter: the value checked against them is a launch configuration, a str, and
            # the help prints str(choices), so an enum member there is a repr a user reads.
            odd = [c for c in choices if type(c) is not str]
            if odd:
                raise LaunchRuleError(DECLARE, f"choices of {name!r} are not plain Text: {odd!r}")
        self.name = name
        self.default_value = default_value
        self.description = description
        self.choices = choices

    def execute(self, context: Context) -> None:
        if self.name not in context.launch_configurations:
            if self.default_value is None:
                raise LaunchRuleError(
                    DECLARE, f'Required launch argument "{self.name}" was not provided.'
                )
            context.launch_configurations[self.name] = perform(context, self.default_value)
        value = context.launch_configurations[self.name]
        if self.choices is not None and value not in self.choices:
            raise LaunchRuleError(
                DECLARE,
                f'Argument "{self.name}" provided value "{value}" is not valid. Valid options '
                f"are: {self.choices}",
            )


class OpaqueFunction(Action):
    def __init__(self, *, function: Callable[..., Any], args: Any = None, kwargs: Any = None):
        self.function = function
        self.args = list(args or [])
        self.kwargs = dict(kwargs or {})

    def execute(self, context: Context) -> list[Action] | None:
        result = self.function(context, *self.args, **self.kwargs)
        if result is not None and not all(isinstance(a, Action) for a in result):
            raise LaunchRuleError("opaque_function.py", f"{result!r} holds a non-Action")
        return result


class SetEnvironmentVariable(Action):
    def __init__(self, name: Any, value: Any, **kwargs: Any) -> None:
        _check_substitutions(name, "environment variable name")
        _check_substitutions(value, "environment variable value")
        self.name, self.value = name, value

    def execute(self, context: Context) -> None:
        context.environment[perform(context, self.name)] = perform(context, self.value)


class LogInfo(Action):
    def __init__(self, *, msg: Any, **kwargs: Any) -> None:
        _check_substitutions(msg, "LogInfo msg")
        self.msg = msg


class ExecuteProcess(Action):
    """EXECUTE: ``cmd`` is an iterable of SomeSubstitutionsType; only its keywords exist."""

    def __init__(self, *, cmd: Iterable[Any], **kwargs: Any) -> None:
        unknown = set(kwargs) - PROCESS_KWARGS
        if unknown:
            raise LaunchRuleError(EXECUTE, f"unexpected keyword arguments {sorted(unknown)}")
        self.cmd = list(cmd)
        for part in self.cmd:
            _check_substitutions(part, "cmd element", EXECUTE)
        self.kwargs = kwargs
        self.performed_cmd: list[str] = []

    def execute(self, context: Context) -> None:
        self.performed_cmd = [perform(context, part) for part in self.cmd]


def _check_parameter_value(name: str, value: Any) -> None:
    """NORMALIZE (normalize_parameter_dict): the value types a parameter dict may hold."""
    if isinstance(value, Mapping):
        for key, sub in value.items():
            _check_parameter_value(f"{name}.{key}", sub)
    elif isinstance(value, str | Substitution | float | bool | int | bytes | ParameterValue):
        return
    elif isinstance(value, Sequence):
        allowed = (float, int, str, bool, Substitution)
        bad = [v for v in value if not isinstance(v, allowed)]
        if bad:
            raise LaunchRuleError(NORMALIZE, f"parameter {name!r}: subvalues {bad!r} not allowed")
    else:
        raise LaunchRuleError(NORMALIZE, f"Unexpected type for parameter value {value!r}")


def _evaluated(context: Context, value: Any) -> Any:
    """evaluate_parameters: substitutions performed, ParameterValue typed by its value_type."""
    if isinstance(value, Mapping):
        return {k: _evaluated(context, v) for k, v in value.items()}
    if isinstance(value, ParameterValue):
        text = perform(context, value.value)
        return yaml.safe_load(text) if value.value_type is not str else text
    if isinstance(value, Substitution):
        return perform(context, value)
    if isinstance(value, list | tuple):
        return [_evaluated(context, v) for v in value]
    return value


class Node(ExecuteProcess):
    """NODE: ``parameters`` a list (ensure_argument_type(parameters, (list))) of files or
    dicts; the name and namespace validated by rclpy's rules once performed; each dict
    written with ``yaml.dump`` to the file the node reads."""

    def __init__(
        self,
        *,
        executable: Any,
        package: Any = None,
        name: Any = None,
        namespace: Any = "",
        exec_name: Any = None,
        parameters: Any = None,
        remappings: Any = None,
        ros_arguments: Any = None,
        arguments: Any = None,
        **kwargs: Any,
    ) -> None:
        super().__init__(cmd=[executable, *(arguments or [])], **kwargs)
        for what, value in (("package", package), ("name", name), ("namespace", namespace)):
            if value is not None:
                _check_substitutions(value, what, NODE)
        if parameters is not None:
            if not isinstance(parameters, list):
                raise LaunchRuleError(NODE, f"parameters {parameters!r} is not a list")
            for entry in parameters:
                if isinstance(entry, Mapping):
                    _check_parameter_value("", entry)
                elif not isinstance(entry, pathlib.Path):
                    _check_substitutions(entry, "parameter file", NORMALIZE)
        for rule in remappings or []:
            if len(rule) != 2:
                raise LaunchRuleError(NODE, f"remapping {rule!r} is not a (from, to) pair")
            for side in rule:
                _check_substitutions(side, "remapping", NODE)
        self.package, self.executable, self.name, self.namespace = (
            package,
            executable,
            name,
            namespace,
        )
        self.parameters = parameters or []
        self.remappings = remappings or []
        self.performed_name = ""
        self.performed_namespace = ""
        self.parameter_files: list[str] = []
        self.parameter_dicts: list[dict[str, Any]] = []

    def execute(self, context: Context) -> None:
        super().execute(context)
        if self.name is not None:
            self.performed_name = perform(context, self.name)
            validate_node_name(self.performed_name)
        namespace = perform(context, self.namespace)
        if namespace and not namespace.startswith("/"):
            namespace = "/" + namespace
        if namespace:
            validate_namespace(namespace)
        self.performed_namespace = namespace
        for entry in self.parameters:
            if isinstance(entry, Mapping):
                params = _evaluated(context, entry)
                # _create_params_file_from_dict writes yaml.dump (the full Dumper), and the
                # node's rcl reads plain YAML: a Python tag (an enum, a tuple) cannot load.
                text = yaml.dump({"/**": {"ros__parameters": params}})
                try:
                    loaded = yaml.safe_load(text)
                except yaml.YAMLError as exc:
                    raise LaunchRuleError(
                        NODE, f"parameters do not dump as plain YAML: {exc}"
                    ) from exc
                self.parameter_dicts.append(loaded["/**"]["ros__parameters"])
            else:
                path = str(entry) if isinstance(entry, pathlib.Path) else perform(context, entry)
                # Stricter: upstream only warns; a params file that does not exist is an
                # anti-pattern the design names.
                if not pathlib.Path(path).is_file():
                    raise LaunchRuleError(NODE, f"Parameter file path is not a file: {path}")
                self.parameter_files.append(path)


class ParameterValue:
    def __init__(self, value: Any, *, value_type: Any = None) -> None:
        _check_substitutions(value, "ParameterValue", NORMALIZE)
        self.value, self.value_type = value, value_type


class LaunchDescription:
    def __init__(self, initial_entities: Iterable[Action] | None = None) -> None:
        self.entities = list(initial_entities or [])
        for entity in self.entities:
            if not isinstance(entity, Action):
                raise LaunchRuleError("launch_description.py", f"{entity!r} is not an Action")


def _modules() -> dict[str, types.ModuleType]:
    tables = {
        "launch": {"LaunchDescription": LaunchDescription, "Action": Action},
        "launch.actions": {
            "DeclareLaunchArgument": DeclareLaunchArgument,
            "ExecuteProcess": ExecuteProcess,
            "LogInfo": LogInfo,
            "OpaqueFunction": OpaqueFunction,
            "SetEnvironmentVariable": SetEnvironmentVariable,
        },
        "launch.substitutions": {
            "LaunchConfiguration": LaunchConfiguration,
            "TextSubstitution": TextSubstitution,
        },
        "launch_ros": {},
        "launch_ros.actions": {"Node": Node},
        "launch_ros.parameter_descriptions": {"ParameterValue": ParameterValue},
    }
    modules = {}
    for name, attributes in tables.items():
        module = types.ModuleType(name)
        module.__dict__.update(attributes)
        modules[name] = module
    return modules


def load(path: pathlib.Path, monkeypatch: Any) -> types.ModuleType:
    """Import a launch file with this stand-in as its ``launch`` and ``launch_ros``."""
    for name, module in _modules().items():
        monkeypatch.setitem(sys.modules, name, module)
    spec = importlib.util.spec_from_file_location(f"launch_file_{path.stem}", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def run(launch_file: types.ModuleType, arguments: Mapping[str, str]) -> list[Action]:
    """Execute a launch file's description as the launch service would (depth first) with
    ``name:=value`` arguments; the executed actions, in order."""
    context = Context(arguments)
    executed: list[Action] = []
    pending: list[Action] = list(launch_file.generate_launch_description().entities)
    while pending:
        action = pending.pop(0)
        returned = action.execute(context) or []
        executed.append(action)
        pending[:0] = returned
    return executed
