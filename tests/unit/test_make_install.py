"""`make install`'s stamps: a second run does nothing, and each input rebuilds what it should.

Dry runs only (`make -q`, `make -n -W FILE`): seconds, nothing is built. Skipped where the
venv was not made by `make install` (the Docker image runs these tests without one).
"""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
VENV = REPO / ".venv"
INTERFACE_PACKAGES = (
    "src/vel_gripper_interfaces",
    "interfaces/venv_only/control_msgs",
    "interfaces/venv_only/tf2_msgs",
)
BUILD = "tools/build_interfaces.sh"

pytestmark = pytest.mark.skipif(
    shutil.which("make") is None
    or Path(sys.prefix).resolve() != VENV.resolve()
    or not (VENV / ".interfaces").is_file(),
    reason="not running in the venv that `make install` built",
)


def _make(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        ["make", "--no-print-directory", *args],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )


def _interface_inputs() -> list[str]:
    files = [BUILD, "tools/cmake/wheel_include_fix.cmake", "requirements.txt", "constraints.txt"]
    for pkg in INTERFACE_PACKAGES:
        files += [f"{pkg}/CMakeLists.txt", f"{pkg}/package.xml"]
        for pattern in ("msg/*.msg", "srv/*.srv", "action/*.action"):
            files += [str(p.relative_to(REPO)) for p in sorted((REPO / pkg).glob(pattern))]
    return files


def test_a_second_make_install_does_nothing():
    out = _make("-q", "install")
    assert out.returncode == 0, f"`make install` would run again:\n{_make('-n', 'install').stdout}"


@pytest.mark.parametrize("changed", _interface_inputs())
def test_an_interface_input_rebuilds_the_interfaces(changed):
    out = _make("-n", "-W", changed, "install")
    assert out.returncode == 0, out.stderr
    assert BUILD in out.stdout, f"changing {changed} would not rebuild the interfaces"


def test_a_python_package_manifest_reinstalls_without_recompiling_the_interfaces():
    out = _make("-n", "-W", "src/vel_gripper_driver/setup.py", "install")
    assert out.returncode == 0, out.stderr
    assert "pip install" in out.stdout
    assert BUILD not in out.stdout


@pytest.mark.parametrize(
    "changed",
    [
        "firmware/src/velg.c",
        "firmware/sim/plant.c",
        "src/vel_gripper_driver/vel_gripper_driver/protocol.py",
        "tools/avr_toolchain.sh",
    ],
)
def test_a_firmware_input_rebuilds_the_firmware(changed):
    out = _make("-n", "-W", changed, "install")
    assert out.returncode == 0, out.stderr
    assert "bash tools/avr_toolchain.sh" in out.stdout  # installs the toolchain if missing
    assert "-C firmware" in out.stdout, f"changing {changed} would not rebuild the firmware"
