"""An unstructured tet10 half-model of the fold finger, refined at its re-entrant edges.

The same solid as ``mesh.py`` (its ``_layout``: band, blocks, one connected cavity; the half
z >= 0, mm), built with gmsh's OpenCASCADE kernel and meshed in 10-node tetrahedra. The
re-entrant edges (the solid wraps 270 degrees around them: the cavity's inner corners, the
fold gaps' bottom corners) carry the stress singularities that make a uniform mesh converge
at about O(h) (README); a size field puts ``edge_size_m`` on them and lets the size grow by
``growth`` mm per mm of distance up to ``element_size_m``. Unlike the tensor-product hex
grid, the refinement stays local. The point sets are ``mesh.py``'s, so the lock and the
measurements work unchanged.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from vel_gripper_model import FingerGeometry

from .mesh import (
    MM_PER_M,
    FingerMesh,
    FloatArray,
    IntArray,
    _Layout,
    _layout,
    _solid_cells,
    _with_sets,
)

#: The far-field element size (m): gmsh sizes are refused outside this range (below it a
#: finger has millions of DOFs, above it one element spans a block).
TET_ELEMENT_SIZE_RANGE_M = (0.3e-3, 6e-3)
#: The size at the re-entrant edges (m): a fraction of the 1.2-1.5 mm walls.
EDGE_SIZE_RANGE_M = (0.05e-3, 3e-3)
#: Size growth away from the edges (mm per mm): below 0.1 the refinement is no longer local,
#: above 1 neighbouring elements differ by more than 2x in size.
GROWTH_RANGE = (0.1, 1.0)
#: Probe offset (mm) for classifying an edge by the solid around it (walls are >= 1.2 mm).
_PROBE_MM = 1e-3
#: gmsh's tet10 node order ends in edges (3,0), (3,2), (3,1); felupe's (VTK) in (0,3),
#: (1,3), (2,3): the last two swap.
GMSH_TO_FELUPE_TET10 = np.array([0, 1, 2, 3, 4, 5, 6, 7, 9, 8])
_GMSH_TET10 = 11


@dataclass(frozen=True)
class TetMeshOptions:
    """A tet10 mesh: far-field size, size at the re-entrant edges (m), growth (mm/mm)."""

    element_size_m: float = 2e-3
    edge_size_m: float = 0.3e-3
    growth: float = 0.3

    def __post_init__(self) -> None:
        for name, rng in (
            ("element_size_m", TET_ELEMENT_SIZE_RANGE_M),
            ("edge_size_m", EDGE_SIZE_RANGE_M),
            ("growth", GROWTH_RANGE),
        ):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
                raise ValueError(f"{name} = {v!r} must be a finite number")
            if not rng[0] <= v <= rng[1]:
                raise ValueError(f"{name} = {v!r} is outside [{rng[0]:g}, {rng[1]:g}]")
        if self.edge_size_m > self.element_size_m:
            raise ValueError(
                f"edge_size_m = {self.edge_size_m!r} must not exceed "
                f"element_size_m = {self.element_size_m!r}"
            )

    @property
    def label(self) -> str:
        """Short name, e.g. ``t2.0e0.30r0.3`` (far size, edge size in mm, growth)."""
        s = MM_PER_M
        return f"t{self.element_size_m * s:.1f}e{self.edge_size_m * s:.2f}r{self.growth:g}"


def _solid_at(p: FloatArray, lay: _Layout) -> np.ndarray:
    """Which points lie inside the half finger's solid."""
    inside = (p[:, 0] > 0) & (p[:, 0] < lay.length) & (p[:, 1] > 0) & (p[:, 2] > 0)
    return inside & (p[:, 2] < lay.z[-1]) & _solid_cells(p, lay)


def reentrant(a: FloatArray, b: FloatArray, lay: _Layout) -> bool:
    """Whether the axis-aligned edge a-b is re-entrant: 3 of 4 probes around it are solid."""
    axis = int(np.argmax(np.abs(b - a)))
    i, j = (k for k in range(3) if k != axis)
    mid = 0.5 * (a + b)
    probes = np.tile(mid, (4, 1))
    for n, (si, sj) in enumerate(((1, 1), (1, -1), (-1, 1), (-1, -1))):
        probes[n, i] += si * _PROBE_MM
        probes[n, j] += sj * _PROBE_MM
    return int(_solid_at(probes, lay).sum()) == 3


def _build_solid(gmsh: object, lay: _Layout) -> None:
    occ = gmsh.model.occ  # type: ignore[attr-defined]
    zb, h1, top = lay.z[-1], lay.y[3], lay.y[-1]
    band = occ.addBox(0.0, 0.0, 0.0, lay.length, h1, zb)
    blocks = [occ.addBox(x0, 0.0, 0.0, x1 - x0, top, zb) for x0, x1 in lay.blocks_x]
    solid, _ = occ.fuse([(3, band)], [(3, t) for t in blocks])
    tools = [
        (3, occ.addBox(x[0], y[0], z[0], x[1] - x[0], y[1] - y[0], z[1] - z[0]))
        for x, y, z in lay.cavity
    ]
    occ.cut(solid, tools)
    occ.synchronize()


def _size_field(gmsh: object, lay: _Layout, o: TetMeshOptions) -> list[int]:
    """Distance-threshold field on the re-entrant curves; their tags."""
    model = gmsh.model  # type: ignore[attr-defined]
    curves = []
    for _, tag in model.getEntities(1):
        x0, y0, z0, x1, y1, z1 = model.getBoundingBox(1, tag)
        if reentrant(np.array([x0, y0, z0]), np.array([x1, y1, z1]), lay):
            curves.append(tag)
    h, h0 = o.element_size_m * MM_PER_M, o.edge_size_m * MM_PER_M
    f = model.mesh.field
    dist = f.add("Distance")
    f.setNumbers(dist, "CurvesList", curves)
    f.setNumber(dist, "Sampling", 200)
    thr = f.add("Threshold")
    f.setNumber(thr, "InField", dist)
    f.setNumber(thr, "SizeMin", h0)
    f.setNumber(thr, "SizeMax", h)
    f.setNumber(thr, "DistMin", 0.0)
    f.setNumber(thr, "DistMax", (h - h0) / o.growth)
    f.setAsBackgroundMesh(thr)
    return curves


def _gmsh_tet10(lay: _Layout, o: TetMeshOptions) -> tuple[FloatArray, IntArray]:
    import gmsh  # type: ignore[import-untyped]  # noqa: PLC0415 - optional and heavy, only for tet meshes

    gmsh.initialize(interruptible=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.model.add("finger")
        _build_solid(gmsh, lay)
        _size_field(gmsh, lay, o)
        for name, v in (
            ("Mesh.MeshSizeExtendFromBoundary", 0),
            ("Mesh.MeshSizeFromPoints", 0),
            ("Mesh.MeshSizeFromCurvature", 0),
            ("Mesh.ElementOrder", 2),
            ("Mesh.SecondOrderLinear", 1),
            ("Mesh.Optimize", 1),
            ("General.NumThreads", 1),
        ):
            gmsh.option.setNumber(name, v)
        gmsh.model.mesh.generate(3)
        tags, coords, _ = gmsh.model.mesh.getNodes()
        _, elem_nodes = gmsh.model.mesh.getElementsByType(_GMSH_TET10)
    finally:
        gmsh.finalize()
    index = np.zeros(int(tags.max()) + 1, dtype=int)
    index[tags.astype(int)] = np.arange(len(tags))
    cells = index[elem_nodes.astype(int).reshape(-1, 10)][:, GMSH_TO_FELUPE_TET10]
    points = coords.reshape(-1, 3)
    used, inverse = np.unique(cells, return_inverse=True)
    return points[used], inverse.reshape(cells.shape)


def finger_tet_mesh(geometry: FingerGeometry, options: TetMeshOptions | None = None) -> FingerMesh:
    """Mesh ``geometry``'s half finger (z >= 0) in tet10, refined at the re-entrant edges."""
    if not isinstance(geometry, FingerGeometry):
        raise TypeError(f"geometry = {geometry!r} must be a FingerGeometry")
    o = options if options is not None else TetMeshOptions()
    lay = _layout(geometry)
    points, cells = _gmsh_tet10(lay, o)
    fm = _with_sets(points, cells, geometry.n_folds, lay)
    return replace(fm, cell_type="tetra10")
