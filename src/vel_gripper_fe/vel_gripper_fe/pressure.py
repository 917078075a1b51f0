"""Follower pressure on a tet10 mesh's cavity (tri6 faces), as a felupe item.

felupe 11.3 has ``RegionQuadraticTetra`` but no boundary region for tetrahedra, so its
``SolidBodyPressure`` cannot load a tet10 cavity. This item does what that one does for
hexahedra: the force per deformed area, on node a of a face,

    f_a = -p * sum_gp w N_a (a1 x a2),   a1 = dx/dr, a2 = dx/ds (deformed tangents),

with a1 x a2 the solid's outward normal (it points into the cavity), so the load pushes
into the solid; the tangent is df_a/dx_b = -p sum_gp w N_a (-[a2]x dN_b/dr + [a1]x dN_b/ds).
felupe's Newton multiplies both by ``assemble.multiplier`` = -1 (an external force), as
for its own pressure item. Units: mm, MPa, N.
"""

from __future__ import annotations

from types import SimpleNamespace
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.sparse import coo_matrix, csr_matrix

from .mesh import FingerMesh

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int_]

#: The four faces of a felupe (VTK-order) tet10 as tri6 (corners, then the edge points
#: (0,1), (1,2), (2,0)), each ordered so that its normal points out of a positive tet.
TET10_FACES = np.array(
    [
        [0, 2, 1, 6, 5, 4],
        [0, 1, 3, 4, 8, 7],
        [1, 2, 3, 5, 9, 8],
        [0, 3, 2, 7, 9, 6],
    ]
)
#: Triangle quadrature (degree 5, 7 points: Dunavant): the force integrand N_a (a1 x a2)
#: is degree 4 on a straight-sided tri6. Points (r, s), weights summing to 1/2.
_A1, _B1 = 0.059715871789770, 0.470142064105115
_A2, _B2 = 0.797426985353087, 0.101286507323456
QUAD_POINTS = np.array(
    [[1 / 3, 1 / 3], [_B1, _B1], [_A1, _B1], [_B1, _A1], [_B2, _B2], [_A2, _B2], [_B2, _A2]]
)
QUAD_WEIGHTS = 0.5 * np.array([0.225] + [0.132394152788506] * 3 + [0.125939180544827] * 3)


def boundary_faces(cells: IntArray) -> IntArray:
    """The tri6 faces on the boundary of a tet10 mesh, oriented out of the solid."""
    faces = cells[:, TET10_FACES].reshape(-1, 6)
    key = np.sort(faces[:, :3], axis=1)
    _, first, count = np.unique(key, axis=0, return_index=True, return_counts=True)
    return np.asarray(faces[first[count == 1]], dtype=int)


def cavity_faces(mesh: FingerMesh) -> IntArray:
    """The boundary faces whose six points all lie on the cavity's walls."""
    faces = boundary_faces(mesh.cells)
    return faces[np.all(mesh.cavity[faces], axis=1)]


def tri6_shape(rs: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Shape functions (q, 6) and their (r, s) derivatives (q, 6, 2) at points (q, 2)."""
    r, s = rs[:, 0], rs[:, 1]
    t = 1.0 - r - s
    n = np.stack(
        [t * (2 * t - 1), r * (2 * r - 1), s * (2 * s - 1), 4 * t * r, 4 * r * s, 4 * s * t], 1
    )
    dr = np.stack([1 - 4 * t, 4 * r - 1, 0 * r, 4 * (t - r), 4 * s, -4 * s], 1)
    ds = np.stack([1 - 4 * t, 0 * r, 4 * s - 1, -4 * r, 4 * r, 4 * (t - s)], 1)
    return n, np.stack([dr, ds], 2)


def _skew(v: FloatArray) -> FloatArray:
    """[v]x with [v]x w = v x w, over the leading axes."""
    z = np.zeros_like(v[..., 0])
    x, y, w = v[..., 0], v[..., 1], v[..., 2]
    return np.stack(
        [np.stack([z, -w, y], -1), np.stack([w, z, -x], -1), np.stack([-y, x, z], -1)], -2
    )


class TetCavityPressure:
    """felupe item: follower pressure (MPa, per deformed area) on tri6 ``faces``."""

    def __init__(self, field: Any, points_mm: FloatArray, faces: IntArray) -> None:
        self.field = field
        self.points_mm = np.asarray(points_mm, dtype=float)
        self.faces = np.asarray(faces, dtype=int)
        self.pressure_mpa = 0.0
        self._n, self._dn = tri6_shape(QUAD_POINTS)
        self._n_dof = 3 * len(self.points_mm)
        dofs = (3 * self.faces[:, :, None] + np.arange(3)).reshape(len(self.faces), 18)
        self._dofs = dofs
        self.assemble = SimpleNamespace(vector=self._vector, matrix=self._matrix, multiplier=-1.0)
        self.results = SimpleNamespace(update_statevars=lambda: None)

    def update(self, pressure_mpa: float) -> None:
        self.pressure_mpa = float(pressure_mpa)

    def _tangents(self, field: Any | None) -> tuple[FloatArray, FloatArray]:
        f = self.field if field is None else field
        x = (self.points_mm + np.asarray(f[0].values, dtype=float))[self.faces]
        a1 = np.einsum("qa,fai->fqi", self._dn[:, :, 0], x)
        a2 = np.einsum("qa,fai->fqi", self._dn[:, :, 1], x)
        return a1, a2

    def area_vectors_mm2(self, field: Any | None = None) -> FloatArray:
        """Each face's area vector (faces, 3), outward of the solid, deformed by ``field``."""
        a1, a2 = self._tangents(field)
        return np.asarray(np.einsum("q,fqi->fi", QUAD_WEIGHTS, np.cross(a1, a2)), dtype=float)

    def _vector(self, field: Any | None = None, parallel: bool = False, **_: Any) -> csr_matrix:
        a1, a2 = self._tangents(field)
        f = -self.pressure_mpa * np.einsum("q,qa,fqi->fai", QUAD_WEIGHTS, self._n, np.cross(a1, a2))
        rows = self._dofs.ravel()
        return coo_matrix((f.ravel(), (rows, np.zeros_like(rows))), shape=(self._n_dof, 1)).tocsr()

    def _matrix(self, field: Any | None = None, parallel: bool = False, **_: Any) -> csr_matrix:
        a1, a2 = self._tangents(field)
        wn = QUAD_WEIGHTS[:, None] * self._n
        k = np.einsum("qa,qb,fqij->faibj", wn, -self._dn[:, :, 0], _skew(a2))
        k += np.einsum("qa,qb,fqij->faibj", wn, self._dn[:, :, 1], _skew(a1))
        k *= -self.pressure_mpa
        nf = len(self.faces)
        rows = np.broadcast_to(self._dofs[:, :, None], (nf, 18, 18))
        cols = np.broadcast_to(self._dofs[:, None, :], (nf, 18, 18))
        return coo_matrix(
            (k.reshape(nf, 18, 18).ravel(), (rows.ravel(), cols.ravel())),
            shape=(self._n_dof, self._n_dof),
        ).tocsr()
