"""Run the ``vel-gripper`` CLI as a real process, as a user would."""

from __future__ import annotations

import subprocess
import sys

#: The CLI's own default reply timeout.
CLI_TIMEOUT_S = 5.0
#: Longest a whole CLI process may run in a test.
CLI_PROCESS_TIMEOUT_S = 60.0


def run_cli(
    *args: str, namespace: str | None = None, timeout_s: float = CLI_TIMEOUT_S
) -> subprocess.CompletedProcess[str]:
    cmd = [sys.executable, "-m", "vel_gripper_bringup", "--timeout", str(timeout_s)]
    if namespace is not None:
        cmd += ["--namespace", namespace]
    return subprocess.run(
        [*cmd, *args], capture_output=True, text=True, timeout=CLI_PROCESS_TIMEOUT_S, check=False
    )
