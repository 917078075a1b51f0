"""Domain reservation: two live processes never get the same ROS domain ID (D9)."""

import fcntl
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from vel_gripper_common.domains import DOMAIN_IDS, LOCK_DIR

CODE = "from vel_gripper_common.domains import isolate_ros_domain; print(isolate_ros_domain())"


def test_a_second_process_gets_the_one_free_id():
    LOCK_DIR.mkdir(parents=True, exist_ok=True)
    held, free = [], None
    for domain_id in DOMAIN_IDS:  # hold every ID some other live process does not hold
        f = (LOCK_DIR / f"{domain_id}.lock").open("ab")
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            f.close()
            continue
        if free is None:
            free = domain_id  # leave exactly one for the child
            fcntl.flock(f, fcntl.LOCK_UN)
            f.close()
            continue
        held.append(f)
    try:
        assert free is not None, "no free domain ID to test with"
        env = {k: v for k, v in os.environ.items() if k != "ROS_DOMAIN_ID"}
        out = subprocess.run(
            [sys.executable, "-c", CODE],
            env=env,
            capture_output=True,
            text=True,
            timeout=30,
            check=True,
        )
        # pid % 100 would have picked by pid, colliding with the IDs held here.
        assert int(out.stdout) == free
    finally:
        for f in held:
            f.close()


def test_an_inherited_domain_id_wins():
    env = {**os.environ, "ROS_DOMAIN_ID": "42"}
    out = subprocess.run(
        [sys.executable, "-c", CODE],
        env=env,
        capture_output=True,
        text=True,
        timeout=30,
        check=True,
    )
    assert out.stdout.strip() == "42"


TESTS = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("inherited", [None, "42"])
def test_each_pytest_worker_reserves_a_domain_of_its_own(tmp_path, inherited):
    # Two workers that shared the controller's ID saw each other's nodes ("another
    # /vel_gripper/driver is already running"). Each worker runs this file once.
    for helper in ("conftest.py", "harness.py"):
        shutil.copy(TESTS / helper, tmp_path)
    (tmp_path / "test_domain.py").write_text(
        "import os, pathlib\n"
        "def test_domain():\n"
        "    worker = os.environ['PYTEST_XDIST_WORKER']\n"
        "    pathlib.Path(__file__).with_name(worker).write_text(os.environ['ROS_DOMAIN_ID'])\n"
    )
    env = {k: v for k, v in os.environ.items() if k != "ROS_DOMAIN_ID"}
    if inherited is not None:
        env["ROS_DOMAIN_ID"] = inherited
    run = [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "--rootdir"]
    subprocess.run(
        [*run, str(tmp_path), "-n", "2", "--dist", "each", str(tmp_path)],
        env=env,
        capture_output=True,
        text=True,
        timeout=60,
        check=True,
    )
    ids = [(tmp_path / w).read_text() for w in ("gw0", "gw1")]
    assert ids[0] != ids[1]
    assert all(int(i) in DOMAIN_IDS for i in ids)
