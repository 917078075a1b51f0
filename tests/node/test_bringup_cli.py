"""The CLI's verbs parse as documented, and the client's new methods check their arguments
before any call (rclpy, a private context, no gripper running)."""

from __future__ import annotations

import time

import pytest

from vel_gripper_bringup import cli
from vel_gripper_bringup.client import GripperClient, GripperUnavailableError

#: A client wait that must fail fast here: nothing publishes in this namespace.
SHORT_TIMEOUT_S = 0.5


def parse(*argv: str):
    return cli.build_parser().parse_args(list(argv))


def test_length_takes_free_folds_or_locked_folds():
    a = parse("length", "6")
    assert (a.folds, a.locked, a.run) == (6, False, cli.cmd_length)
    a = parse("length", "--locked", "3")
    assert (a.folds, a.locked) == (3, True)


@pytest.mark.parametrize("argv", [("length",), ("length", "six"), ("length", "2.5")])
def test_length_without_a_whole_number_is_a_usage_error(argv, capsys):
    with pytest.raises(SystemExit) as exc:
        parse(*argv)
    assert exc.value.code == cli.EXIT_UNAVAILABLE
    assert "length" in capsys.readouterr().err


@pytest.mark.parametrize("verb", ["state", "joints"])
def test_state_and_joints_watch(verb):
    a = parse(verb, "--watch", "2.5")
    assert a.watch == 2.5
    assert parse(verb).watch == 0.0


def test_every_verb_has_its_own_parser_function():
    names = {add.__name__ for add in cli.VERB_PARSERS}
    assert {"_add_length", "_add_joints", "_add_state", "_add_command"} <= names
    helps = cli.build_parser().format_help()
    for verb in ("length", "joints", "state", "command", "mode"):
        assert f"    {verb} " in helps


@pytest.fixture(scope="module")
def client():
    with GripperClient("/nobody_here") as c:
        yield c


@pytest.mark.parametrize(
    ("kwargs", "words"),
    [
        ({}, "give free_folds or locked_folds, not both or neither"),
        ({"free_folds": 3, "locked_folds": 7}, "not both or neither"),
        ({"free_folds": True}, "free_folds True must be an integer"),
        ({"free_folds": 2.0}, "free_folds 2.0 must be an integer"),
        ({"locked_folds": "3"}, "locked_folds '3' must be an integer"),
        ({"free_folds": 256}, "free_folds 256 must be in [0, 255] (uint8)"),
        ({"free_folds": -1}, "free_folds -1 must be in [0, 255] (uint8)"),
    ],
)
def test_set_effective_length_refuses_what_the_service_cannot_carry(client, kwargs, words):
    with pytest.raises(ValueError) as exc:
        client.set_effective_length(**kwargs, timeout_s=SHORT_TIMEOUT_S)
    assert words in str(exc.value)


def test_locked_folds_need_the_driver_s_status_and_say_so_in_bounded_time(client):
    t0 = time.monotonic()
    with pytest.raises(GripperUnavailableError) as exc:
        client.set_effective_length(locked_folds=3, timeout_s=SHORT_TIMEOUT_S)
    assert time.monotonic() - t0 < 5.0
    assert "driver topic /nobody_here/status not seen within 0.5 s" in str(exc.value)
    assert "vel-gripper launch" in str(exc.value)


def test_joint_states_name_the_missing_topic(client):
    with pytest.raises(GripperUnavailableError, match="/nobody_here/joint_states not seen"):
        client.joint_states(SHORT_TIMEOUT_S)


def test_a_stream_the_client_does_not_follow_is_a_value_error():
    with (
        GripperClient("/nobody_here", follow=frozenset({"pressure"})) as c,
        pytest.raises(ValueError, match="does not follow 'status'"),
    ):
        c.status(SHORT_TIMEOUT_S)


@pytest.mark.parametrize(
    ("argv", "words"),
    [
        (
            ("state", "--watch", "-1"),
            "argument --watch: '-1' must be a finite number of seconds >= 0",
        ),
        (("joints", "--watch", "nan"), "'nan' must be a finite number of seconds >= 0"),
        (
            ("command", "0.5", "--wait", "0"),
            "argument --wait: '0' must be a finite number of seconds > 0",
        ),
        (("grasp", "--grasp-timeout", "inf"), "'inf' must be a finite number of seconds > 0"),
        (("bench", "--calls", "0"), "argument --calls: '0' must be a whole number >= 1"),
        (("bench", "--calls", "x"), "argument --calls: 'x' is not a whole number"),
    ],
)
def test_a_bad_wait_or_count_is_a_usage_error_naming_value_and_limit(argv, words, capsys):
    with pytest.raises(SystemExit) as exc:
        parse(*argv)
    assert exc.value.code == cli.EXIT_UNAVAILABLE
    assert words in capsys.readouterr().err
