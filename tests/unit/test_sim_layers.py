"""The sim is a runtime plus a lab: the runtime modules never import the lab or matplotlib,
and inside the lab only ``plots`` imports matplotlib (an AST scan of every module)."""

from __future__ import annotations

import ast
import runpy
import sys
from pathlib import Path

import pytest

SIM = Path(__file__).resolve().parents[2] / "src" / "vel_gripper_sim" / "vel_gripper_sim"
LAB = SIM / "lab"
#: The deprecated ``python -m vel_gripper_sim.experiments``: it forwards to the lab's CLI
#: when run, and holds nothing else (test_the_old_experiments_command_only_forwards).
CLI_ALIAS = SIM / "experiments.py"
RUNTIME = sorted(p for p in SIM.rglob("*.py") if LAB not in p.parents and p != CLI_ALIAS)


def imported_modules(path: Path, text: str | None = None) -> set[str]:
    """Every module ``path`` (or ``text`` as if it were there) imports, as absolute dotted
    names; ``from a import b`` gives both ``a`` and ``a.b`` (``b`` may be a module)."""
    parts = path.relative_to(SIM.parent).with_suffix("").parts
    package = parts if path.name == "__init__.py" else parts[:-1]
    found: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text() if text is None else text)):
        if isinstance(node, ast.Import):
            found |= {alias.name for alias in node.names}
        elif isinstance(node, ast.ImportFrom):
            base = ".".join(package[: len(package) - node.level + 1]) if node.level else ""
            base = ".".join(x for x in (base, node.module) if x)
            found.add(base)
            found |= {f"{base}.{alias.name}" for alias in node.names}
    return found


def _is(module: str, root: str) -> bool:
    return module == root or module.startswith(root + ".")


def test_the_scan_sees_the_runtime_and_the_lab():
    names = {p.name for p in RUNTIME}
    assert {"world.py", "fidelity.py", "node.py", "session.py", "scenes.py"} <= names
    assert (LAB / "cli.py").is_file() and not any(LAB in p.parents for p in RUNTIME)


def test_the_scan_resolves_relative_imports():
    text = "from . import lab\nfrom .lab.plots import figure\nimport matplotlib.pyplot\n"
    found = imported_modules(SIM / "chain.py", text)
    assert {"vel_gripper_sim.lab", "vel_gripper_sim.lab.plots", "matplotlib.pyplot"} <= found
    assert "vel_gripper_sim.lab.common" in imported_modules(LAB / "cli.py", "from . import common")


@pytest.mark.parametrize("path", RUNTIME, ids=lambda p: str(p.relative_to(SIM)))
def test_the_runtime_never_imports_the_lab_or_matplotlib(path):
    bad = {
        m for m in imported_modules(path) if _is(m, "vel_gripper_sim.lab") or _is(m, "matplotlib")
    }
    assert not bad, f"{path.relative_to(SIM)} imports {sorted(bad)}"


def test_only_the_labs_plots_import_matplotlib():
    importers = {
        p.name for p in LAB.rglob("*.py") if any(_is(m, "matplotlib") for m in imported_modules(p))
    }
    assert importers == {"plots.py"}


def test_the_old_experiments_command_only_forwards(monkeypatch, capsys):
    """``python -m vel_gripper_sim.experiments`` still runs the lab's CLI, and says it is
    deprecated; imported, the module defines nothing."""
    tree = ast.parse(CLI_ALIAS.read_text())
    assert not [n for n in tree.body if isinstance(n, ast.FunctionDef | ast.ClassDef)]
    monkeypatch.setattr(sys, "argv", ["experiments", "--help"])
    deprecated = pytest.warns(DeprecationWarning, match="vel_gripper_sim.lab")
    with deprecated, pytest.raises(SystemExit) as exit_:
        runpy.run_module("vel_gripper_sim.experiments", run_name="__main__")
    assert exit_.value.code == 0
    assert "python -m vel_gripper_sim.lab" in capsys.readouterr().out
