"""What the solver reads off a deformed mesh: block rotations, fold angles, fold-wall gaps.

Angles follow the model's sense: positive bends the finger toward its strain-limiting
layer (the model's ``centerline`` turns toward +y; in the mesh frame that is a rotation
about -z). A block's rotation is the best-fit rigid rotation (2-D Kabsch, in the bending
plane) of all its points, the band beneath it included (a block is not rigid: the short
tip block's upper part turns about 25 % more than its whole; the whole is the feasibility
study's measure and is kept); fold j's angle is block j's rotation minus block
j-1's, and the tip angle is the tip block's rotation. Each rotation alone is an atan2's,
in (-180, 180] deg; neighbouring blocks turn by one fold (far less than 180 deg), so the
rotations are unwrapped from the base along the finger, and a finger curled past 180 deg
reads its whole turn (a 100 mm finger read -167.8 deg for 191.8 at 130 kPa before).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from .mesh import MM_PER_M, FingerMesh

FloatArray = NDArray[np.float64]


def _rotation_rad(ref: FloatArray, cur: FloatArray) -> float:
    """Best-fit rotation angle (rad, about +z) taking the (x, y) cloud ``ref`` to ``cur``."""
    a = ref[:, :2] - ref[:, :2].mean(axis=0)
    b = cur[:, :2] - cur[:, :2].mean(axis=0)
    h = a.T @ b
    return float(np.arctan2(h[0, 1] - h[1, 0], h[0, 0] + h[1, 1]))


def block_rotations_rad(mesh: FingerMesh, displacement_mm: FloatArray) -> FloatArray:
    """Each block's rotation (model sense, rad), base block first, unwrapped along the finger."""
    cur = mesh.points_mm + displacement_mm
    raw = np.array([-_rotation_rad(mesh.points_mm[i], cur[i]) for i in mesh.blocks])
    return np.asarray(np.unwrap(raw), dtype=np.float64)


def fold_angles_rad(rotations_rad: FloatArray) -> FloatArray:
    """Fold j's angle: the turn between the blocks on either side of it (rad)."""
    return np.diff(rotations_rad)


def _one_side_gap_mm(
    cur: FloatArray, side_a: NDArray[np.int_], side_b: NDArray[np.int_], normal_b: FloatArray
) -> float:
    """Smallest distance of A's points from B's surface along B's (rotated) normal."""
    tree = cKDTree(cur[side_b])
    _, nearest = tree.query(cur[side_a])
    return float(np.min((cur[side_a] - cur[side_b][nearest]) @ normal_b))


def gaps_m(mesh: FingerMesh, displacement_mm: FloatArray, rotations_rad: FloatArray) -> FloatArray:
    """Smallest deformed gap across each fold's facing walls (m); negative: they overlap.

    Each point of one wall is measured from its nearest point of the other along that
    wall's normal, turned by its block's rotation (the tangent-plane distance, which stays
    accurate for small gaps, where point-to-point distances would not). Both directions
    are taken and the smaller kept.
    """
    cur = mesh.points_mm + displacement_mm
    out = np.empty(mesh.n_folds)
    for j, (left, right) in enumerate(mesh.gap_faces):
        # The left block's face looks along +x, the right block's along -x (at rest); a
        # model-sense rotation r turns the mesh by -r about z.
        r_left, r_right = -rotations_rad[j], -rotations_rad[j + 1]
        n_left = np.array([np.cos(r_left), np.sin(r_left), 0.0])
        n_right = -np.array([np.cos(r_right), np.sin(r_right), 0.0])
        g = min(
            _one_side_gap_mm(cur, right, left, n_left),
            _one_side_gap_mm(cur, left, right, n_right),
        )
        out[j] = g / MM_PER_M
    return out
