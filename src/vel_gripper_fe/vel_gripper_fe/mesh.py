"""A structured hex20 half-model of the fold finger, built from ``FingerGeometry``.

The finger is a union of boxes (the layout of ``FingerGeometry``: base block, n folds on
the pitch, tip block), so it is meshed as a grid on the breakpoints of every wall with the
cells in the cavity and in the fold gaps deleted, then given edge midpoints (20-node
serendipity hexahedra). Frame, in mm inside this module: x along the finger from the base,
y up from the strain-limiting bottom layer, z across the width; the model is the half
z >= 0 of the finger, cut at its mid-width symmetry plane.

Layout (the feasibility study's reading of the paper; its cross-section figure is missing):

- a band 0 <= y <= h_1 along the whole length L = n * pitch: bottom layer t_b, a channel,
  the connector's top wall t_c, side walls t_w;
- n + 1 blocks up to y = H_1 between the fold joints: interior blocks are a long, the base
  and tip blocks a/2; joint j is at x = pitch/2 + (j - 1) pitch with a gap l_c;
- one connected cavity: the channel t_b < y < h_1 - t_c from x = t_w to L - t_cap plus each
  block's chamber, inset by t_w and closed by a top wall t_c; the end cap t_cap at the
  fingertip is ``tip_cap_thickness_m``, t_w when that is None (the model and sim ignore it).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from vel_gripper_model import FingerGeometry

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int_]
BoolArray = NDArray[np.bool_]

MM_PER_M = 1e3
#: Coordinates closer than this (mm) are the same breakpoint or lie on the same face.
COORD_TOL_MM = 1e-6
#: The default in-plane element size (m) and elements through each wall: the feasibility
#: study's CI mesh (2 mm, 2 through the wall: within about 1 % of its finest 2-fold mesh).
DEFAULT_ELEMENT_SIZE_M = 2e-3
DEFAULT_WALL_ELEMENTS = 2
#: Element sizes outside this range (m) are refused: below it a finger has millions of
#: DOFs, above it one element spans a block.
ELEMENT_SIZE_RANGE_M = (0.2e-3, 10e-3)
#: Elements through each wall: 1 is 15-35 % too flexible (feasibility study), 6 is plenty.
WALL_ELEMENTS_RANGE = (1, 6)
#: Graded meshes: away from a wall, the element size grows from the wall elements' size by
#: at most this much per mm of distance (0 is a uniform mesh, the default). The walls meet
#: at re-entrant edges whose stress singularity makes a uniform mesh converge slowly
#: (README: 3 % per halving at 100k DOFs on 2 folds); grading puts the elements there.
GRADING_RANGE = (0.0, 2.0)
#: Samples per interval for inverting the graded mesh's size function (exact enough: the
#: node positions move by under 1e-4 of an element from 400 on).
_GRADING_SAMPLES = 2000


@dataclass(frozen=True)
class MeshOptions:
    """Mesh density: in-plane element size (m), elements through each wall, grading.

    ``grading`` > 0 grades every interval between walls: the element size starts at the
    size of the wall elements beside it and grows by ``grading`` per unit of distance
    (mm per mm) up to ``element_size_m``; 0 (the default) spaces it uniformly.
    """

    element_size_m: float = DEFAULT_ELEMENT_SIZE_M
    wall_elements: int = DEFAULT_WALL_ELEMENTS
    grading: float = 0.0

    def __post_init__(self) -> None:
        h = self.element_size_m
        lo, hi = ELEMENT_SIZE_RANGE_M
        if isinstance(h, bool) or not isinstance(h, int | float) or not math.isfinite(h):
            raise ValueError(f"element_size_m = {h!r} must be a finite number")
        if not lo <= h <= hi:
            raise ValueError(f"element_size_m = {h!r} m is outside [{lo:g}, {hi:g}] m")
        w = self.wall_elements
        if isinstance(w, bool) or not isinstance(w, int):
            raise ValueError(f"wall_elements = {w!r} must be an int")
        if not WALL_ELEMENTS_RANGE[0] <= w <= WALL_ELEMENTS_RANGE[1]:
            raise ValueError(f"wall_elements = {w} is outside {list(WALL_ELEMENTS_RANGE)}")
        g = self.grading
        if isinstance(g, bool) or not isinstance(g, int | float) or not math.isfinite(g):
            raise ValueError(f"grading = {g!r} must be a finite number")
        if not GRADING_RANGE[0] <= g <= GRADING_RANGE[1]:
            raise ValueError(f"grading = {g!r} is outside {list(GRADING_RANGE)}")

    @property
    def label(self) -> str:
        """Short name, e.g. ``h2.0w2`` or, graded, ``h2.0w2g0.5``."""
        base = f"h{self.element_size_m * MM_PER_M:.1f}w{self.wall_elements}"
        return f"{base}g{self.grading:g}" if self.grading > 0 else base


@dataclass(frozen=True)
class FingerMesh:
    """The mesh (mm) and the point sets the solver and the measurements need.

    ``blocks[i]`` holds the points of block i, the band beneath it included (0 is the base
    block, n the tip block); ``block_tops[i]`` the points on its top face y = H_1;
    ``gap_faces[j-1]`` the two wall faces (block j-1's, block j's) facing across fold j.
    """

    points_mm: FloatArray
    cells: IntArray
    n_folds: int
    base: IntArray
    symmetry: IntArray
    cavity: BoolArray
    blocks: tuple[IntArray, ...]
    block_tops: tuple[IntArray, ...]
    gap_faces: tuple[tuple[IntArray, IntArray], ...]
    #: felupe's cell type: "hexahedron20" here, "tetra10" from ``tetmesh.finger_tet_mesh``.
    cell_type: str = "hexahedron20"

    @property
    def dofs(self) -> int:
        """Displacement degrees of freedom (3 per point; p and J are condensed per cell)."""
        return 3 * len(self.points_mm)


@dataclass(frozen=True)
class _Layout:
    """Breakpoints (mm) of the geometry: block x ranges and the cavity boxes."""

    blocks_x: tuple[tuple[float, float], ...]
    length: float
    y: tuple[float, ...]
    z: tuple[float, ...]
    cavity: tuple[tuple[tuple[float, float], ...], ...]  # boxes ((x0,x1),(y0,y1),(z0,z1))
    walls: tuple[tuple[float, float], ...]  # wall intervals on any axis (for refinement)


def _layout(g: FingerGeometry) -> _Layout:
    s = MM_PER_M
    a, lc, h1, tw, tc, tb, big_h, b = (
        g.a * s, g.l_c * s, g.h_1 * s, g.t_w * s, g.t_c * s, g.t_b * s, g.H_1 * s, g.b * s,
    )  # fmt: skip
    pitch, n = g.fold_pitch * s, g.n_folds
    length = n * pitch
    if a / 2.0 <= 2.0 * tw:
        raise ValueError(
            f"a = {g.a!r} m: the base and tip blocks (a/2 long) need room for two walls "
            f"t_w = {g.t_w!r} m and a chamber (a/2 > 2 t_w)"
        )
    if big_h - tc <= h1:
        raise ValueError(f"H_1 = {g.H_1!r} m: the blocks must rise above h_1 + t_c")
    joints = [pitch / 2.0 + j * pitch for j in range(n)]
    edges = [0.0] + [x for j in joints for x in (j - lc / 2.0, j + lc / 2.0)] + [length]
    blocks = tuple((edges[2 * i], edges[2 * i + 1]) for i in range(n + 1))
    # the end cap closes the cavity at the fingertip: t_w unless it has its own thickness
    cap = tw if g.tip_cap_thickness_m is None else g.tip_cap_thickness_m * s
    ends = [tw] * n + [cap]  # the wall at each block's far end
    zc = b / 2.0 - tw
    cavity = [((tw, length - cap), (tb, h1 - tc), (0.0, zc))]
    cavity += [
        ((x0 + tw, x1 - e), (tb, big_h - tc), (0.0, zc))
        for (x0, x1), e in zip(blocks, ends, strict=True)
    ]
    walls = [(x0, x0 + tw) for x0, _ in blocks]
    walls += [(x1 - e, x1) for (_, x1), e in zip(blocks, ends, strict=True)]
    walls += [(0.0, tb), (h1 - tc, h1), (big_h - tc, big_h), (zc, b / 2.0)]
    return _Layout(
        blocks, length, (0.0, tb, h1 - tc, h1, big_h - tc, big_h), (0.0, zc, b / 2.0),
        tuple(cavity), tuple(walls),
    )  # fmt: skip


def _axis(
    breaks: list[float], walls: tuple[tuple[float, float], ...], o: MeshOptions
) -> FloatArray:
    """Grid coordinates: wall intervals get ``wall_elements``, others about ``element_size``."""
    h = o.element_size_m * MM_PER_M
    bp = np.unique(np.round(np.asarray(breaks), 9))
    out = [bp[:1]]
    for x0, x1 in itertools.pairwise(bp):
        is_wall = any(
            abs(x0 - w0) < COORD_TOL_MM and abs(x1 - w1) < COORD_TOL_MM for w0, w1 in walls
        )
        if is_wall:
            out.append(np.linspace(x0, x1, o.wall_elements + 1)[1:])
        elif o.grading > 0:
            out.append(_graded(x0, x1, _end_sizes(x0, x1, walls, o), h, o.grading)[1:])
        else:
            n = max(1, math.ceil((x1 - x0) / h - 1e-9))
            out.append(np.linspace(x0, x1, n + 1)[1:])
    return np.concatenate(out)


def _end_sizes(
    x0: float, x1: float, walls: tuple[tuple[float, float], ...], o: MeshOptions
) -> tuple[float, float]:
    """The wall element size at each end of [x0, x1] (the element size where no wall is)."""
    h = o.element_size_m * MM_PER_M

    def at(x: float) -> float:
        sizes = [
            (w1 - w0) / o.wall_elements
            for w0, w1 in walls
            if abs(w0 - x) < COORD_TOL_MM or abs(w1 - x) < COORD_TOL_MM
        ]
        return min(sizes, default=h)

    return at(x0), at(x1)


def _graded(x0: float, x1: float, ends: tuple[float, float], h: float, rate: float) -> FloatArray:
    """Nodes on [x0, x1] for the size s(d) = min(end + rate d, h) from each end."""
    x = np.linspace(x0, x1, _GRADING_SAMPLES + 1)
    size = np.minimum.reduce(
        [np.full_like(x, h), ends[0] + rate * (x - x0), ends[1] + rate * (x1 - x)]
    )
    inv = 1.0 / size
    xi = np.concatenate([[0.0], np.cumsum(0.5 * (inv[1:] + inv[:-1]) * np.diff(x))])
    n = max(1, math.ceil(xi[-1] - 1e-9))
    nodes = np.interp(np.linspace(0.0, xi[-1], n + 1), xi, x)
    nodes[0], nodes[-1] = x0, x1
    return nodes


def _inside(c: FloatArray, box: tuple[tuple[float, float], ...]) -> BoolArray:
    """Points strictly (open box) or, with tolerance, on the closed box."""
    m = np.ones(len(c), dtype=bool)
    for k, (lo, hi) in enumerate(box):
        m &= (c[:, k] > lo - COORD_TOL_MM) & (c[:, k] < hi + COORD_TOL_MM)
    return m


def _strictly_inside(c: FloatArray, box: tuple[tuple[float, float], ...]) -> BoolArray:
    m = np.ones(len(c), dtype=bool)
    for k, (lo, hi) in enumerate(box):
        m &= (c[:, k] > lo + COORD_TOL_MM) & (c[:, k] < hi - COORD_TOL_MM)
    return m


def _solid_cells(centroids: FloatArray, lay: _Layout) -> BoolArray:
    y_top, h1 = lay.y[-1], lay.y[3]
    solid = centroids[:, 1] < h1
    for x0, x1 in lay.blocks_x:
        solid |= (centroids[:, 0] > x0) & (centroids[:, 0] < x1) & (centroids[:, 1] < y_top)
    for box in lay.cavity:
        solid &= ~_strictly_inside(centroids, box)
    return solid


def finger_mesh(geometry: FingerGeometry, options: MeshOptions | None = None) -> FingerMesh:
    """Mesh ``geometry``'s half finger (z >= 0) in hex20 at ``options``' density."""
    import felupe as fem  # noqa: PLC0415 - heavy; the module's constants import without it

    if not isinstance(geometry, FingerGeometry):
        raise TypeError(f"geometry = {geometry!r} must be a FingerGeometry")
    o = options if options is not None else MeshOptions()
    lay = _layout(geometry)
    xb = [v for blk in lay.blocks_x for v in blk]
    xb += [v for box in lay.cavity for v in box[0]] + [lay.length]
    x = _axis(xb, lay.walls, o)
    y = _axis(list(lay.y), lay.walls, o)
    z = _axis(list(lay.z), lay.walls, o)
    grid = fem.Grid(x, y, z)
    pts = np.asarray(grid.points, dtype=float)
    cells = np.asarray(grid.cells)
    cells = cells[_solid_cells(pts[cells].mean(axis=1), lay)]
    used, cells = np.unique(cells, return_inverse=True)
    hex8 = fem.Mesh(pts[used], cells.reshape(-1, 8), "hexahedron")
    hex20 = hex8.convert(order=2)
    p = np.asarray(hex20.points, dtype=float)
    return _with_sets(p, np.asarray(hex20.cells), geometry.n_folds, lay)


def _with_sets(p: FloatArray, cells: IntArray, n: int, lay: _Layout) -> FingerMesh:
    on = np.isclose
    h1, y_top = lay.y[3], lay.y[-1]
    cavity = np.zeros(len(p), dtype=bool)
    for box in lay.cavity:
        cavity |= _inside(p, box)
    blocks, tops = [], []
    for x0, x1 in lay.blocks_x:
        in_x = (p[:, 0] > x0 - COORD_TOL_MM) & (p[:, 0] < x1 + COORD_TOL_MM)
        blocks.append(np.flatnonzero(in_x))
        tops.append(np.flatnonzero(in_x & on(p[:, 1], y_top, atol=COORD_TOL_MM)))
    tall = p[:, 1] > h1 - COORD_TOL_MM
    faces = []
    for j in range(1, n + 1):
        left = np.flatnonzero(tall & on(p[:, 0], lay.blocks_x[j - 1][1], atol=COORD_TOL_MM))
        right = np.flatnonzero(tall & on(p[:, 0], lay.blocks_x[j][0], atol=COORD_TOL_MM))
        faces.append((left, right))
    return FingerMesh(
        points_mm=p,
        cells=cells,
        n_folds=n,
        base=np.flatnonzero(on(p[:, 0], 0.0, atol=COORD_TOL_MM)),
        symmetry=np.flatnonzero(on(p[:, 2], 0.0, atol=COORD_TOL_MM)),
        cavity=cavity,
        blocks=tuple(blocks),
        block_tops=tuple(tops),
        gap_faces=tuple(faces),
    )
