"""The README's first-run commands, as written, in a fresh clone (issue 31, item 9).

The commands are read from the README's "Install and first run" block each run, so the
test follows the README, and runs them in one shell, in order, as a user types them: the
``git clone`` (of this repository, for ``<this repo>``), ``make demo``, the activation
line and ``vel-gripper --help``. Each one's output is checked against what the README says
it does.

One thing is not the user's: building the venv (minutes). After the clone the test links
the clone's ``.venv`` to the venv running the tests, already installed by ``make install``,
and dates the clone's files before that venv's stamps, so that ``make`` finds its install
steps done. Before any ``make`` target runs, ``make -q`` must confirm that the venv's
stamps are up to date; otherwise the test stops (exit 97) rather than let ``make``
reinstall the shared venv from a throwaway clone. So the commands, the Makefile and the
README are the clone's; the Python code is the venv's editable install (this working tree).
"""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest
from demo_checks import DEMO_STEPS, STAMPS, check_demo, venv_installed

pytestmark = [pytest.mark.integration, pytest.mark.timeout(300)]

REPO = Path(__file__).resolve().parents[2]
README = REPO / "README.md"
SECTION = "## Install and first run"
VENV = Path(sys.prefix)
#: Longest the whole block may take: the demo is about 25 s on an idle machine.
BLOCK_TIMEOUT_S = 240.0
#: Marks each command's output in the shell's.
MARK = "@@@quick-start@@@"
#: The shell's exit when the venv would be rebuilt (the test refuses to run make then).
REFUSED_EXIT = 97


def quick_start_commands(text: str) -> list[str]:
    """The commands of the first ```bash block after SECTION, comments stripped."""
    section = text.split(SECTION, 1)
    assert len(section) == 2, f"README has no {SECTION!r} section"
    block = re.search(r"```bash\n(.*?)```", section[1], re.S)
    assert block is not None, f"no ```bash block under {SECTION!r}"
    commands = []
    for line in block.group(1).splitlines():
        command = line.split(" #", 1)[0].strip()
        if command and not command.startswith("#"):
            commands.append(command)
    return commands


def _harness_after_clone() -> str:
    """Inserted after the clone: reuse the built venv, never rebuild it (module doc)."""
    stamps = " ".join(f".venv/{s}" for s in STAMPS)
    return "\n".join(
        [
            f"ln -s {shlex.quote(str(VENV))} .venv",
            "git ls-files -z | xargs -0 touch -h -d '2000-01-01 00:00:00'",
            f"make -q {stamps} || {{ echo 'make would rebuild the venv' >&2; "
            f"exit {REFUSED_EXIT}; }}",
        ]
    )


def script(commands: list[str]) -> str:
    lines = ["set -e"]
    for command in commands:
        lines.append(f"echo {shlex.quote(f'{MARK} {command}')}")
        lines.append(command.replace("<this repo>", shlex.quote(str(REPO))))
        if command.startswith("git clone"):
            lines.append(_harness_after_clone())
    lines.append(f"echo {MARK} done")
    return "\n".join(lines) + "\n"


def outputs(stdout: str) -> dict[str, str]:
    """Each command's output, by the command as the README writes it."""
    found: dict[str, str] = {}
    for chunk in stdout.split(MARK + " ")[1:]:
        command, _, out = chunk.partition("\n")
        found[command] = out
    return found


def test_the_readme_names_the_first_run_commands_a_user_types():
    commands = quick_start_commands(README.read_text())
    assert commands[0].startswith("git clone <this repo> "), commands
    assert "make demo" in commands
    assert "source .venv/bin/activate" in commands
    assert commands.index("source .venv/bin/activate") < commands.index("vel-gripper --help")


@pytest.mark.skipif(not venv_installed(), reason="needs the venv of `make install`")
def test_the_quick_start_runs_as_written_in_a_fresh_clone(tmp_path):
    commands = quick_start_commands(README.read_text())
    # Never a clone from elsewhere: the placeholder is what the test substitutes.
    assert commands[0].startswith("git clone <this repo> "), commands[0]
    env = {k: v for k, v in os.environ.items() if k not in {"VIRTUAL_ENV", "MAKEFLAGS"}}
    # A user's shell: the venv is not on the PATH until the README's activation line.
    env["PATH"] = os.pathsep.join(
        p for p in env.get("PATH", "").split(os.pathsep) if not p.startswith(str(VENV))
    )
    run = subprocess.run(
        ["bash", "-c", script(commands)],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=BLOCK_TIMEOUT_S,
        check=False,
    )
    assert run.returncode != REFUSED_EXIT, f"refused to rebuild the venv:\n{run.stderr}"
    out = outputs(run.stdout)
    assert run.returncode == 0, (
        f"exit {run.returncode} in {list(out)[-1]!r}:\n{run.stdout[-3000:]}\n{run.stderr[-3000:]}"
    )
    assert list(out) == [*commands, "done"]
    clone = tmp_path / commands[0].replace("<this repo>", "REPO").split()[3]
    cloned = quick_start_commands((clone / "README.md").read_text())
    assert cloned == commands, "the working tree's quick start is not committed yet"
    demo = out["make demo"]
    for step in DEMO_STEPS:
        row = next((x for x in demo.splitlines() if x.startswith(step)), None)
        assert row is not None and row.endswith(("HELD", "DROPPED")), demo[-3000:]
    check_demo(clone / "out", demo)  # the demo's own checks (its one run in this venv)
    helps = out["vel-gripper --help"]
    assert helps.startswith("usage: vel-gripper"), helps
    for verb in ("launch", "length", "joints", "state", "command", "grasp"):
        assert f"    {verb} " in helps, helps
