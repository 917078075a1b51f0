"""One equilibrium with a polygon object (:mod:`.pairs`' slots, the fingers touching each
other included): the compiled :func:`.kernel_polygon.evaluate` under the same damped
Newton as the round object's (:func:`.kernel.newton`'s steps, limits, damping and
tests, compiled with the evaluation: :func:`.kernel_polygon.newton`), and the commit of
a converged step's stick state with its hand-over across a hinge.

:class:`PolygonContact` gives :class:`.grasp.QuasiStaticGrasp` the calls the round
object's modules give it (``solve``, ``commit``, ``assemble``, ``empty_memory``).
"""

from __future__ import annotations

import functools
from typing import Any

import numpy as np

from vel_gripper_sim.objects import BOX_SHAPES, ObjectSpec
from vel_gripper_sim.quasi_static.geometry import FloatArray
from vel_gripper_sim.quasi_static.kernel import (
    CRAWL_DAMPING,
    DIVERGING_RATIO,
    MAX_HALVINGS,
    MAX_ITERATIONS,
    MAX_JOINT_STEP_RAD,
    MAX_OBJECT_STEP_M,
    MIN_DAMPING,
    RUNAWAY_M,
    SLOW_ITERATIONS,
    SLOW_RATIO,
    STALL_HALVINGS,
    STALL_ITERATIONS,
    STALL_RATIO,
    TOL_FORCE_N,
    TOL_MOMENT_NM,
)
from vel_gripper_sim.quasi_static.kernel_polygon import evaluate, newton
from vel_gripper_sim.quasi_static.pairs import (
    KIND,
    KIND_FINGERS,
    OUTLINE_BODY,
    VERTEX_BODY,
    VERTEX_INDEX,
    A,
    empty_pair_memory,
    kernel_shapes,
    object_parts,
    slot_table,
)
from vel_gripper_sim.quasi_static.polygon_commit import commit_slots
from vel_gripper_sim.quasi_static.solver import (
    CONE_INSET,
    Contacts,
    Geometry,
    Memory,
    Problem,
    Solution,
    kernel_inputs,
)


class PolygonContact:
    """The slots of one problem's object and fingers, and their evaluation."""

    def __init__(self, prob: Problem, spec: ObjectSpec) -> None:
        n = prob.fingers[0].n
        parts, counts = object_parts(spec)
        assert prob.palm is not None
        self.n = n
        slots, neighbours = _tables(n, tuple(int(c) for c in counts), parts.shape[1])
        self.slots, self.neighbours = slots.copy(), neighbours.copy()
        self.shapes = kernel_shapes(prob.hand, parts, counts, prob.palm, spec.friction)
        #: Slots whose force counts as the finger's on the object (not finger on finger).
        self.on_object = self.slots[:, KIND] != KIND_FINGERS
        #: The Newton run's constants, the second-order correction on for box objects only.
        self.constants = NEWTON_CONSTANTS.copy()
        self.constants[-1] = 1.0 if spec.shape in BOX_SHAPES else 0.0

    def empty_memory(self, prob: Problem) -> Memory:
        """No friction carried on any slot."""
        force, a_local, b_local, donor = empty_pair_memory(len(self.slots))
        return Memory(force, a_local, b_local, donor)

    def evaluate(self, prob: Problem, q: FloatArray, mem: Memory) -> tuple[Any, ...]:
        """The kernel's outputs at ``q``."""
        return tuple(evaluate(np.asarray(q, dtype=float), *self._args(prob, mem)))

    def _args(self, prob: Problem, mem: Memory) -> tuple[Any, ...]:
        """:func:`.kernel_polygon.evaluate`'s inputs after ``q``, for the load now set."""
        scal, hand, law, _, _, stiff, _ = kernel_inputs(prob, _circle_memory(prob))
        memory = (mem.force, mem.finger_local, mem.object_local, mem.donor)
        return scal, hand, law, self.shapes, self.slots, memory, stiff

    def assemble(
        self, prob: Problem, q: FloatArray, mem: Memory
    ) -> tuple[FloatArray, FloatArray, Contacts, Geometry]:
        """Residual, tangent, the contacts on the object and the geometry at ``q``."""
        ev = self.evaluate(prob, q, mem)
        return ev[0], ev[1], self.contacts_of(ev), self.geometry_of(ev)

    def contacts_of(self, ev: tuple[Any, ...]) -> Contacts:
        """The touching slots on the object, each named by its finger-side body (a)."""
        idx = np.flatnonzero(ev[7] & self.on_object)
        return Contacts(
            self.slots[idx, A],
            ev[5][idx],
            ev[4][idx],
            ev[8][idx],
            ev[9][idx],
            ev[10][idx],
            ev[11][idx],
            np.zeros(len(idx)),
        )

    def geometry_of(self, ev: tuple[Any, ...]) -> Geometry:
        """Segment poses and every slot's gap, normal, vertex, touching and forces."""
        keys = ("poses", "gap", "normal", "point", "touching", "lam", "ft", "sliding")
        return dict(
            zip(keys, (ev[2], ev[3], ev[4], ev[5], ev[7], ev[8], ev[9], ev[10]), strict=True)
        )

    def solve(
        self, prob: Problem, q0: FloatArray, mem: Memory, stall: bool = False, patient: bool = False
    ) -> Solution:
        """Damped Newton from ``q0``, as :func:`.kernel.newton` (its docstring)."""
        q, ok, iterations, evals, ev = newton(
            np.array(q0, dtype=float), self._args(prob, mem), stall, patient, self.constants
        )
        contacts, geo = self.contacts_of(ev), self.geometry_of(ev)
        return Solution(q, bool(ok), int(iterations), int(evals), contacts, geo, ev[1])

    def commit(self, prob: Problem, sol: Solution, mem: Memory) -> Contacts:
        """Store the converged step's stick forces and every slot's material points in
        ``mem`` (:func:`.polygon_commit.commit_slots`, with the hand-over)."""
        _, pose = prob.split(sol.q)
        memory = (mem.force, mem.finger_local, mem.object_local, mem.donor)
        geo = sol.geo
        ev = tuple(geo[k] for k in ("normal", "point", "touching", "lam", "ft", "sliding"))
        commit_slots(
            geo["poses"], np.ascontiguousarray(pose, dtype=float), ev, self.slots, self.neighbours,
            CONE_INSET, memory,
        )  # fmt: skip
        return sol.contacts


def _circle_memory(prob: Problem) -> Memory:
    """A placeholder memory for :func:`.solver.kernel_inputs` (its memory is not used)."""
    cache = prob.__dict__.get("_placeholder_memory")
    if cache is None:
        m = 2 * prob.fingers[0].n + 3
        cache = Memory(np.zeros((m, 2)), np.zeros((m, 2)), np.zeros((m, 2)))
        prob.__dict__["_placeholder_memory"] = cache
    return cache  # type: ignore[no-any-return]


@functools.lru_cache(maxsize=64)
def _tables(n: int, counts: tuple[int, ...], size: int) -> tuple[Any, Any]:
    """The slot table and its neighbours for ``n`` segments a finger and an object of
    parts with ``counts`` vertices (padded to ``size``): built once a process, as they
    depend on nothing else (building them cost ~1.6 ms of a box hold's ~10 ms)."""
    slots = slot_table(n, np.array(counts, dtype=np.int64), size, fingers=True)
    return slots, _neighbours(slots, n)


def _neighbours(slots: Any, n: int) -> Any:
    """Per slot, the slots of the same object vertex against the neighbouring segments
    of the same finger (-1: none): where a contact passing over a hinge goes."""
    out = np.full((len(slots), 2), -1, dtype=np.int64)
    index = {
        (int(s[OUTLINE_BODY]), int(s[VERTEX_INDEX])): i
        for i, s in enumerate(slots)
        if s[VERTEX_BODY] == 2 * n + 3 and s[OUTLINE_BODY] < 2 * n
    }
    for (box, vertex), i in index.items():
        f, seg = divmod(box, n)
        for j, nb in enumerate((seg - 1, seg + 1)):
            if 0 <= nb < n:
                out[i, j] = index.get((f * n + nb, vertex), -1)
    return out


#: A Newton step that would close a slot deeper than this (m; 10 N at the penalty) is cut
#: to close it this deep. Without it a fingertip corner first touching the knife's flat
#: face went from 88 N of overlap to out of contact and back every iteration (the
#: closing failed at 72.9 kPa): the step from 88 N, 0.45 mrad, misses the contact by
#: its second-order term, 5 nm, more than the light contact's whole overlap.
NEW_CONTACT_DEPTH_M = 1e-6
#: The second-order correction on the support (kernel_polygon.newton), for box objects
#: (BOX_SHAPES) only: on the four box holds it changed no answer beyond 2e-10 relative;
#: on the ejection's 48-gon closed against the palm (ejection.at_palm) it changed the
#: closing's end state and that scene's descent then failed (measured 2026-12-25).
SECOND_ORDER_CORRECTION = 1.0
#: :func:`.kernel_polygon.newton`'s constants, the round object's Newton's (kernel.py).
NEWTON_CONSTANTS = np.array(
    [
        TOL_MOMENT_NM,
        TOL_FORCE_N,
        MAX_ITERATIONS,
        STALL_ITERATIONS,
        STALL_RATIO,
        SLOW_ITERATIONS,
        SLOW_RATIO,
        RUNAWAY_M,
        MAX_JOINT_STEP_RAD,
        MAX_OBJECT_STEP_M,
        MAX_HALVINGS,
        STALL_HALVINGS,
        MIN_DAMPING,
        NEW_CONTACT_DEPTH_M,
        DIVERGING_RATIO,
        CRAWL_DAMPING,
        SECOND_ORDER_CORRECTION,
    ],
    dtype=float,
)
