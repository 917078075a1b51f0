"""The API from the shell and the client library, against real processes (the launcher):
the effective length (``vel-gripper length``, ``GripperClient.set_effective_length``), the
per-fold joint states (``joints``), the lock, contacts and faults in ``state``, and a
rejected GripperCommand goal's reason with its value and limit (``command``)."""

from __future__ import annotations

import pytest
from cli_helpers import run_cli
from harness import LOADED_WATCHDOG, Proc, launch_fixtures, pressure_above, pressure_below

from vel_gripper_bringup.client import GripperClient
from vel_gripper_common.names import joint_names

pytestmark = [pytest.mark.integration, pytest.mark.timeout(300)]

NAMESPACE = "/cli_api_it"
N_FOLDS = 10
VENT_TIMEOUT_S = 10.0
#: Fast simulated hardware: a lock move takes tens of milliseconds.
OVERRIDES = [
    "sim.object=none",
    "sim.opening_m=0.25",
    "driver.mock.tau_s=0.05",
    "driver.mock.speed_mm_per_s=800.0",
    "driver.mock.homing_speed_mm_per_s=800.0",
    "driver.mock.engage_time_s=0.02",
    LOADED_WATCHDOG,
]


launch, client = launch_fixtures(NAMESPACE, OVERRIDES)


def cli(*args: str):
    return run_cli(*args, namespace=NAMESPACE)


def vented(client: GripperClient) -> None:
    assert client.trigger("vent").success
    client.wait_for(pressure_below(2.0), VENT_TIMEOUT_S, "vented")


def test_length_by_free_and_by_locked_folds_prints_the_lock(client):
    vented(client)
    out = cli("length", "6")
    assert (out.returncode, out.stdout.strip()) == (0, "now 6 free, 4 locked folds"), out.stderr
    client.wait_for(lambda s: s.status is not None and s.status.free_folds == 6, 5.0, "6 free")
    out = cli("length", "--locked", "2")
    assert (out.returncode, out.stdout.strip()) == (0, "now 8 free, 2 locked folds"), out.stderr
    out = cli("length", "--locked", "2")
    assert (out.returncode, out.stdout.strip()) == (0, "already 8 free, 2 locked folds")
    out = cli("length", str(N_FOLDS))
    assert out.stdout.strip() == "now 10 free, 0 locked folds (full mode)", out.stderr


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (("0",), "free_folds 0 must be in [1, 10] for 10 folds (10: full mode;"),
        (("11",), "free_folds 11 must be in [1, 10] for 10 folds"),
        (("--locked", "10"), "locked_folds 10 must be in [0, 9] for 10 folds"),
    ],
)
def test_a_bad_length_is_refused_naming_the_value_and_the_range(client, args, words):
    out = cli("length", *args)
    assert out.returncode == 1, out.stdout + out.stderr
    assert out.stdout.startswith("refused: ") and words in out.stdout, out.stdout


def test_a_lock_move_under_pressure_is_refused_with_the_limit(client):
    vented(client)
    assert client.set_pressure_kpa(40.0).success
    client.wait_for(pressure_above(20.0), 10.0, "pressure above 20 kPa")
    out = cli("length", "5")
    assert out.returncode == 1
    assert "lock at 5 free, 5 locked of 10 refused: pressurised" in out.stdout, out.stdout
    assert "limit 3.0 kPa" in out.stdout and "call vent first" in out.stdout
    assert out.stdout.rstrip().endswith("the lock stays at 10 free, 0 locked folds (full mode)")
    vented(client)


def test_the_client_sets_the_length_and_its_status_reports_it(client):
    vented(client)
    reply = client.set_effective_length(locked_folds=3)
    assert (reply.success, reply.free_folds, reply.locked_folds) == (True, 7, 3), reply
    status = client.wait_for(
        lambda s: s.status is not None and s.status.locked_folds == 3, 5.0, "3 locked"
    ).status
    assert status is not None and status.n_folds == N_FOLDS
    assert status.tendon_homed and status.tendon_engaged and not status.tendon_moving
    refused = client.set_effective_length(free_folds=0)
    assert not refused.success and "[1, 10]" in refused.message
    assert (refused.free_folds, refused.locked_folds) == (7, 3)  # unchanged
    assert client.set_effective_length(free_folds=N_FOLDS).success


def test_joints_prints_every_fold_and_watch_prints_newer_messages(client):
    out = cli("joints")
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    assert lines[0].startswith("joint_states  stamp ") and lines[0].endswith("20 joints")
    assert [line.split()[0] for line in lines[2:]] == joint_names(N_FOLDS)
    out = cli("joints", "--watch", "1.2")
    assert out.returncode == 0, out.stderr
    blocks = out.stdout.split("---\n")
    assert len(blocks) >= 2, out.stdout
    stamps = [float(b.split("stamp ")[1].split()[0]) for b in blocks]
    assert stamps == sorted(stamps) and stamps[-1] > stamps[0]
    sample = client.joint_states()
    assert [j.name for j in sample.joints] == joint_names(N_FOLDS)
    assert all(j.velocity_rad_s == j.velocity_rad_s for j in sample.joints)  # none NaN


def test_state_shows_the_lock_the_contacts_and_the_faults(client):
    vented(client)
    assert client.set_effective_length(free_folds=7).success
    out = cli("state")
    assert out.returncode == 0, out.stderr
    text = out.stdout
    assert "mode tip" in text
    assert "lock      7 free, 3 locked folds; tendon homed, clamp engaged, still" in text
    assert "contacts  no object (left 0.0 mm, right 0.0 mm)" in text
    assert "faults    latched none" in text
    assert client.set_effective_length(free_folds=N_FOLDS).success


def test_state_shows_an_object_the_fingers_touch(client):
    vented(client)
    assert client.set_parameters("sim", {"object": "block_202g", "opening_m": 0.06}).success
    assert client.trigger("reset").success
    try:
        assert client.set_pressure_kpa(45.0).success
        client.wait_for(
            lambda s: s.contacts().touching and s.wrench is not None, 20.0, "the block touched"
        )
        out = cli("state")
        assert out.returncode == 0, out.stderr
        assert "contacts  object block_202g touched (left " in out.stdout, out.stdout
        assert "force on the object " in out.stdout
    finally:
        vented(client)
        assert client.set_parameters("sim", {"object": "none", "opening_m": 0.25}).success
        assert client.trigger("reset").success


def test_a_rejected_command_names_the_value_and_the_reachable_range(client):
    vented(client)
    out = cli("command", "5")
    assert out.returncode == 1
    assert out.stdout.startswith("rejected: position 5.0 rad, max_effort 0.0 N*m: "), out.stdout
    assert "position 5.0 rad is outside the reachable range [0, 3.2" in out.stdout
    assert "(10 free folds, cap 130 kPa)" in out.stdout
    assert "log" not in out.stdout  # the reason itself, not a pointer to it
    assert client.set_effective_length(locked_folds=7).success
    out = cli("command", "2")
    assert out.returncode == 1
    assert "position 2.0 rad is outside the reachable range" in out.stdout
    assert "(3 free folds, cap 130 kPa)" in out.stdout, out.stdout
    assert client.set_effective_length(free_folds=N_FOLDS).success
    out = cli("command", "0.5", "--max-effort", "-1")
    assert "max_effort -1.0 N*m is negative; the limit is 0 (none)" in out.stdout


def test_a_second_driver_is_told_the_launcher_s_namespace_option(launch):
    """The refusal gives ``vel-gripper launch --namespace``, not only ros2-run syntax."""
    # The refusal's wording is under test, not discovery's speed: a longer look than the
    # 3 s default, so a loaded CI machine cannot let the twin start (it did once).
    twin = Proc(
        "-m",
        "vel_gripper_driver",
        "--ros-args",
        "-r",
        f"__ns:={NAMESPACE}",
        "-p",
        "duplicate_check_s:=15.0",
    )
    assert twin.finish() == 1, twin.output
    line = next(x for x in twin.lines if "already running" in x)
    assert f"another {NAMESPACE}/driver is already running" in line
    assert "`vel-gripper launch --namespace /other`" in line
    assert "`ros2 run ... --ros-args -r __ns:=/other`" in line
    assert launch.dead() == []


def test_state_names_a_latched_fault_and_its_diagnostic(client):
    vented(client)
    assert client.set_parameter("driver", "mock_faults", "sensor_nan").success
    try:
        client.wait_for(
            lambda s: s.status is not None and "pressure_sensor" in s.status.faults,
            10.0,
            "the pressure_sensor fault latched",
        )
        out = cli("state")
        assert out.returncode == 0, out.stderr
        assert "faults    latched pressure_sensor; `vel-gripper recover`" in out.stdout, out.stdout
        assert f"ERROR {NAMESPACE}/driver: " in out.stdout, out.stdout
    finally:
        assert client.set_parameter("driver", "mock_faults", "none").success
        client.trigger("vent")
        assert client.trigger("recover", timeout_s=10.0).success
        client.wait_for(pressure_below(2.0), VENT_TIMEOUT_S, "vented")
    out = cli("state")
    assert "faults    latched none" in out.stdout, out.stdout


def test_grasp_plot_writes_the_pose_beside_pressure_and_force(client, tmp_path):
    import matplotlib.image as mpimg  # noqa: PLC0415 - matplotlib only here

    vented(client)
    picture = tmp_path / "grasp.png"
    try:
        out = cli("grasp", "block_202g", "--opening", "0.06", "--plot", str(picture))
        assert out.returncode == 0, out.stdout + out.stderr
        assert out.stdout.startswith("grasped: ") and f"picture: {picture}" in out.stdout
        image = mpimg.imread(picture)
        assert image.shape[1] > 1.5 * image.shape[0] and image.std() > 0.01
    finally:
        vented(client)
        assert client.set_parameters("sim", {"object": "none", "opening_m": 0.25}).success
        assert client.trigger("reset").success


def test_state_says_when_the_fingers_press_on_each_other(client):
    """With no object and the fingers close, full pressure curls one into the other."""
    vented(client)
    assert client.set_parameters("sim", {"object": "none", "opening_m": 0.06}).success
    assert client.trigger("reset").success
    try:
        assert client.set_pressure_kpa(80.0).success
        client.wait_for(
            lambda s: (s.contacts().finger_force_n or 0.0) > 0.1, 20.0, "the fingers touched"
        )
        out = cli("state")
        assert out.returncode == 0, out.stderr
        assert "fingers press on each other with " in out.stdout, out.stdout
    finally:
        vented(client)
        assert client.set_parameters("sim", {"object": "none", "opening_m": 0.25}).success
        assert client.trigger("reset").success
