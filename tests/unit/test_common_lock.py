"""The tendon lock as one value (:mod:`vel_gripper_common.lock`), its deprecated
spellings, and a guard that the free/locked sum lives in it alone."""

from __future__ import annotations

import re
import tokenize
from pathlib import Path

import pytest

from vel_gripper_common import modes
from vel_gripper_common.lock import Lock, fold_range
from vel_gripper_common.modes import GripperMode

SRC = Path(__file__).resolve().parents[2] / "src"


def test_a_lock_derives_its_free_folds_mode_and_text():
    tip = Lock.tip(10)  # the paper's preset: 3 free
    assert (tip.locked_folds, tip.free_folds, tip.mode) == (7, 3, GripperMode.TIP)
    assert tip.describe() == "3 free, 7 locked of 10"
    assert tip.is_tip_preset(3) and not tip.is_tip_preset(4)
    full = Lock.full(10)
    assert (full.locked_folds, full.free_folds, full.mode) == (0, 10, GripperMode.FULL)
    assert not full.is_tip_preset(3)
    assert Lock.from_free(10, 6) == Lock(10, 4)
    assert Lock.from_free(10, 10) == full
    assert Lock.for_mode(10, "tip", 4) == Lock(10, 6)
    assert Lock.for_mode(10, GripperMode.FULL, 4) == full


@pytest.mark.parametrize(
    ("make", "reason"),
    [
        (lambda: Lock(10, 10), "locked_folds 10 must be in [0, 9] for 10 folds"),
        (lambda: Lock(10, -1), "locked_folds -1 must be in [0, 9] for 10 folds"),
        (lambda: Lock(10, True), "locked_folds True must be an integer in [0, 9] for 10 folds"),
        (lambda: Lock.from_free(10, 0), "free_folds 0 must be in [1, 10] for 10 folds"),
        (lambda: Lock.from_free(10, 2.5), "free_folds 2.5 must be an integer in [1, 10]"),
        (lambda: Lock.tip(10, 10), "tip_free_folds 10 must be in [1, 9] for 10 folds"),
        (lambda: Lock(1, 0), "n_folds 1 must be >= 2"),
        (lambda: Lock("10", 0), "n_folds '10' must be an integer"),  # type: ignore[arg-type]
    ],
)
def test_a_bad_lock_is_refused_naming_the_value_and_the_range(make, reason):
    with pytest.raises(ValueError, match=re.escape(reason)):
        make()


def test_the_ranges_of_the_three_spellings():
    assert fold_range(10, "locked_folds") == (0, 9)
    assert fold_range(10, "free_folds") == (1, 10)
    assert fold_range(10, "tip_free_folds") == (1, 9)
    assert Lock.check(10, 9) is None and Lock.check(10, 10, "free_folds") is None
    with pytest.raises(ValueError, match="fold count name 'folds'"):
        fold_range(10, "folds")  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("old", "args", "expected", "new"),
    [
        ("locked_folds", (10, 3, "tip"), 7, "Lock.for_mode"),
        ("check_tip_free_folds", (0, 10), "tip_free_folds 0 must be in [1, 9]", "Lock.check"),
        ("tip_free_folds_range", (10,), (1, 9), "fold_range"),
    ],
)
def test_the_old_modes_spellings_still_work_and_warn_naming_the_new(old, args, expected, new):
    with pytest.warns(DeprecationWarning, match=rf"modes\.{old} is deprecated; use .*{new}"):
        function = getattr(modes, old)
    result = function(*args)
    assert result == expected or expected in result
    with pytest.raises(AttributeError, match="no attribute 'no_such_name'"):
        modes.no_such_name  # noqa: B018


# The sum between free and locked folds, written on a fold count: ``n_folds - x``,
# ``n - free``, ``x.n_folds - locked`` and the like. A fold count less one (``n_folds - 1``,
# the last fold's index or a pitch count) is not a lock and is not matched, nor is a
# chain's segment count (``finger.n - self.locked``: welded segments, not folds).
LOCK_SUM = re.compile(
    r"(?i)(?:\bn_folds|(?<![.\w])n)\s*-\s*(?!1\b)\(?\s*[\w.]*(?:free|lock|tip|constrained)\w*"
    r"|\b(?:free|locked)\w*\s*=\s*[\w.]*\bn(?:_folds)?\s*-\s*\w"
)
#: The packages that depend on vel_gripper_common and so can use the Lock. The model and
#: the FE twin do not depend on it (no ROS-side package below them) and compute over arrays
#: of lock counts at once, so their physics keeps its own ``n_free = n_folds - locked``.
LOCK_USERS = (
    "vel_gripper_common",
    "vel_gripper_driver",
    "vel_gripper_sim",
    "vel_gripper_controller",
    "vel_gripper_bringup",
)


def _code_lines(path: Path) -> dict[int, str]:
    """Each line with its strings, docstrings and comments blanked (the expressions
    inside an f-string stay: they are code)."""
    lines = path.read_text().splitlines()
    text = ("STRING", "COMMENT", "FSTRING_MIDDLE")
    with path.open("rb") as stream:
        for token in tokenize.tokenize(stream.readline):
            if tokenize.tok_name[token.type] not in text:
                continue
            (row, col), (end_row, end_col) = token.start, token.end
            for number in range(row, end_row + 1):
                line = lines[number - 1]
                start = col if number == row else 0
                stop = end_col if number == end_row else len(line)
                lines[number - 1] = line[:start] + " " * (stop - start) + line[stop:]
    return dict(enumerate(lines, 1))


def _lock_sums() -> list[str]:
    hits = []
    for package in LOCK_USERS:
        for path in sorted((SRC / package / package).rglob("*.py")):
            if path.name == "lock.py" and package == "vel_gripper_common":
                continue
            for number, code in _code_lines(path).items():
                if LOCK_SUM.search(code):
                    hits.append(f"{path.relative_to(SRC)}:{number}: {code.strip()}")
    return hits


def test_the_free_and_locked_sum_lives_only_in_lock_py():
    assert _lock_sums() == [], "use vel_gripper_common.lock.Lock, not the sum by hand"


@pytest.mark.parametrize(
    "line",
    [
        "free = n - locked_folds",
        "return self.n_folds - self.tip_free_folds",
        "locked = model.geometry.n_folds - DEFAULT_TIP_FREE_FOLDS",
        "free_folds = n - k",
        "x = g.n_folds - (self.locked or 0)",
        '{"free_folds": n - locked}',
        'f"{n - free_folds}"',
    ],
)
def test_the_guard_catches_the_sum_in_its_spellings(line):
    assert LOCK_SUM.search(line)


@pytest.mark.parametrize(
    "line",
    [
        "return (self.n_folds - 1) * pitch",
        "range(n_folds - 1)",
        "x = n - 1",
        "n_free = n_total",
        "return self.fingers[0].n - self.locked",
    ],
)
def test_the_guard_leaves_a_fold_count_less_one_alone(line):
    assert not LOCK_SUM.search(line)
