"""The tendon lock (the paper's antagonistic constraint mechanism) as boundary conditions.

The paper's ACM constrains "the tendon guide side" of the proximal folds: the tendon runs
along the tops of the blocks (the side that lengthens when a fold opens) from the base
mount to its fixing point, and a stepper holds its end. An inextensible, locked tendon
keeps the top fibre of the constrained segment at its length, while the strain-limiting
bottom layer keeps the bottom fibre at its length; a segment whose top and bottom fibres
both keep their length cannot bend.

Two readings, both as Dirichlet conditions on the axial displacement ux (mesh frame):

- ``"tops"`` (the default): ux = 0 on the top face of every block of the locked segment
  (base block to block k for k locked folds). Each locked fold's top then keeps its
  length, so no locked block can translate along the finger, and a locked block can only
  rotate by stretching the bottom layer, which resists it (the test bounds the locked
  folds' angle). This is the tendon fixed to each guide.
- ``"anchor"``: ux = 0 on block k's top face only: the tendon sliding freely through its
  guides, fixed at one point. It keeps only the *sum* of the locked tops' lengths, so a
  locked block can pivot (one fold closing, its neighbour opening); the feasibility
  study saw 15 and 18 degrees. Kept for comparison, not as the reference.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .mesh import FingerMesh

LOCK_KINDS = frozenset({"tops", "anchor"})


def locked_top_points(mesh: FingerMesh, locked_folds: int, kind: str = "tops") -> np.ndarray:
    """Point indices held axially for ``locked_folds`` locked folds (empty for 0)."""
    if kind not in LOCK_KINDS:
        raise ValueError(f"lock kind {kind!r}: expected one of {sorted(LOCK_KINDS)}")
    if locked_folds == 0:
        return np.zeros(0, dtype=int)
    if kind == "anchor":
        return mesh.block_tops[locked_folds]
    return np.unique(np.concatenate(mesh.block_tops[: locked_folds + 1]))


def lock_boundaries(field: Any, mesh: FingerMesh, locked_folds: int, kind: str) -> dict[str, Any]:
    """felupe Boundaries: encastre at the base, uz = 0 on the symmetry plane, the lock."""
    import felupe as fem  # noqa: PLC0415

    n = len(mesh.points_mm)

    def mask(ids: np.ndarray) -> np.ndarray:
        m = np.zeros(n, dtype=bool)
        m[ids] = True
        return m

    u = field[0]
    out = {
        "base": fem.Boundary(u, mask=mask(mesh.base)),
        "symmetry": fem.Boundary(u, mask=mask(mesh.symmetry), skip=(True, True, False)),
    }
    tops = locked_top_points(mesh, locked_folds, kind)
    if tops.size:
        out["lock"] = fem.Boundary(u, mask=mask(tops), skip=(False, True, True))
    return out
