"""The tendon lock as one value: how many of a finger's folds it holds straight.

A :class:`Lock` is the finger's fold count and its **locked** (proximal) folds; the free
folds, the mode and the text a reply shows all derive from those two, here and nowhere
else, so that every door of the system (the ``set_effective_length`` service, the driver's
core and HAL, the status, the sim and the controller's choice) passes the same value.

``locked_folds`` 0 is full mode (the tendon free, every fold bends); 1..n-1 is tip mode
locked at that fold. At least one fold stays free. The configured tip lock is the preset
``tip_free_folds`` (:meth:`Lock.tip`); any other lock is an effective length.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from vel_gripper_common.modes import DEFAULT_TIP_FREE_FOLDS, MIN_N_FOLDS, GripperMode

#: The three ways a lock is spelt at the API: its locked folds, its free folds, or the
#: free folds of the tip preset (which must lock at least one fold).
FoldCount = Literal["locked_folds", "free_folds", "tip_free_folds"]


def fold_range(n_folds: int, name: FoldCount) -> tuple[int, int]:
    """The valid ``name`` for a finger of ``n_folds`` folds, both ends included."""
    if name == "locked_folds":
        return 0, n_folds - 1
    if name == "free_folds":
        return 1, n_folds
    if name == "tip_free_folds":
        return 1, n_folds - 1
    raise ValueError(f"fold count name {name!r} must be locked_folds, free_folds or tip_free_folds")


@dataclass(frozen=True)
class Lock:
    """``locked_folds`` of ``n_folds`` folds held straight by the tendon (0: full mode)."""

    n_folds: int
    locked_folds: int = 0

    def __post_init__(self) -> None:
        reason = check_n_folds(self.n_folds) or Lock.check(self.n_folds, self.locked_folds)
        if reason:
            raise ValueError(reason)

    # -- constructors ------------------------------------------------------------------
    @classmethod
    def full(cls, n_folds: int) -> Lock:
        """No lock: every fold bends."""
        return cls(n_folds, 0)

    @classmethod
    def tip(cls, n_folds: int, tip_free_folds: int = DEFAULT_TIP_FREE_FOLDS) -> Lock:
        """The tip preset: the last ``tip_free_folds`` folds bend (it locks at least one)."""
        reason = Lock.check(n_folds, tip_free_folds, "tip_free_folds")
        if reason:
            raise ValueError(reason)
        return cls.from_free(n_folds, tip_free_folds)

    @classmethod
    def from_free(cls, n_folds: int, free_folds: int) -> Lock:
        """The lock that leaves the last ``free_folds`` folds free (``n_folds``: full)."""
        reason = Lock.check(n_folds, free_folds, "free_folds")
        if reason:
            raise ValueError(reason)
        return cls(n_folds, n_folds - free_folds)

    @classmethod
    def for_mode(
        cls, n_folds: int, mode: GripperMode | str, tip_free_folds: int = DEFAULT_TIP_FREE_FOLDS
    ) -> Lock:
        """Full mode, or the tip preset of ``tip_free_folds``."""
        if GripperMode(mode) is GripperMode.TIP:
            return cls.tip(n_folds, tip_free_folds)
        return cls.full(n_folds)

    # -- views -------------------------------------------------------------------------
    @property
    def free_folds(self) -> int:
        """The distal folds that bend."""
        return self.n_folds - self.locked_folds

    @property
    def mode(self) -> GripperMode:
        """``tip`` while any fold is locked, else ``full``."""
        return GripperMode.TIP if self.locked_folds else GripperMode.FULL

    def is_tip_preset(self, tip_free_folds: int) -> bool:
        """This is the configured tip lock of ``tip_free_folds`` free folds."""
        return self.locked_folds > 0 and self.free_folds == tip_free_folds

    def describe(self) -> str:
        """The lock as free and locked folds, e.g. ``"3 free, 7 locked of 10"``."""
        return f"{self.free_folds} free, {self.locked_folds} locked of {self.n_folds}"

    # -- the one check -----------------------------------------------------------------
    @staticmethod
    def check(n_folds: int, value: object, name: FoldCount = "locked_folds") -> str | None:
        """None if ``value`` is a valid ``name`` for ``n_folds`` folds, else the reason
        naming the value and the range."""
        low, high = fold_range(n_folds, name)
        if isinstance(value, bool) or not isinstance(value, int):
            return f"{name} {value!r} must be an integer in [{low}, {high}] for {n_folds} folds"
        if not low <= value <= high:
            return f"{name} {value} must be in [{low}, {high}] for {n_folds} folds"
        return None


def check_n_folds(n_folds: object) -> str | None:
    """None if ``n_folds`` can carry a lock (an integer >= 2), else the reason."""
    if isinstance(n_folds, bool) or not isinstance(n_folds, int):
        return f"n_folds {n_folds!r} must be an integer"
    if n_folds < MIN_N_FOLDS:
        return f"n_folds {n_folds} must be >= {MIN_N_FOLDS} (tip mode locks at least one fold)"
    return None
