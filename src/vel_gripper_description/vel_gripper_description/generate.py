"""Render the gripper's URDF from the model's finger geometry (xacro).

The xacro (``urdf/vel_gripper.urdf.xacro`` in this package) takes every dimension as an
argument without a default; this module fills them from a
:class:`~vel_gripper_model.FingerModel`, so the URDF and the sim are built from the same
numbers. It places what the sim places (``vel_gripper_sim.chain``, one segment per fold):

* each finger's mount at ``x = -sign * opening / 2`` on the palm (sign +1 left, -1 right),
  turned by -pi/2 so that its x runs down the finger, the inner (contact) face on its
  y = 0 and the fold walls on the outer side;
* fold ``i``'s pivot on the inner edge, ``base_length + (i - 1) * fold_pitch`` from the
  mount; the segment distal to it ``fold_pitch`` long (the last one ``tip_length``);
* the fingertip frame on the last segment's inner corner;
* boxes ``length x H_1 x b``, to the outer side of the inner face.

Joint ``<finger>_fold_<i>`` turns about ``+z`` for the left finger and ``-z`` for the
right: a positive angle closes either finger, the model's (and ``joint_states``') sign.
Its limits are the model's: the fold angle at the top of the model's pressure domain
either way (closing, the folds meet beyond it; opening under a load, the same geometric
bound), and the air moment there as the effort. Imports no ROS.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from importlib.resources import files
from pathlib import Path
from typing import Any

import xacro
import yaml

from vel_gripper_common import layout
from vel_gripper_model import FingerGeometry, FingerModel
from vel_gripper_model.calibration import FORMAT_KEY, load_calibration

#: The xacro, shipped as package data (and installed to share/vel_gripper_description/urdf).
XACRO_FILE = "vel_gripper.urdf.xacro"
#: Velocity bound written into the fold joints' limits (rad/s). Not a model quantity: the
#: folds are passive and the model is static. URDF requires one on a revolute joint;
#: nothing in this project enforces it.
FOLD_VELOCITY_LIMIT_RAD_S = 10.0


def xacro_path() -> Path:
    """The xacro file in this package."""
    return Path(str(files("vel_gripper_description") / "urdf" / XACRO_FILE))


@dataclass(frozen=True)
class DescriptionParams:
    """Every xacro argument, in SI units (m, rad, N m, rad/s)."""

    n_folds: int
    base_length: float
    fold_pitch: float
    tip_length: float
    height: float
    width: float
    opening: float
    palm_thickness: float
    fold_lower: float
    fold_upper: float
    fold_effort: float
    fold_velocity: float
    prefix: str = ""

    def mappings(self) -> dict[str, str]:
        """The xacro arguments as strings; floats in full precision (``repr``)."""
        out = {}
        for f in fields(self):
            value = getattr(self, f.name)
            out[f.name] = repr(value) if isinstance(value, float) else str(value)
        return out


def fold_angle_limits(model: FingerModel) -> tuple[float, float]:
    """(lower, upper) fold angle (rad): minus and plus the fold angle at the top of the
    model's pressure domain (its ``max_fold_angle_rad``, unless the material's stability
    ends the domain first)."""
    upper = float(model.fold_angle(model.domain.max_pressure_pa))
    return -upper, upper


def description_params(
    model: FingerModel | None = None,
    opening_m: float = layout.DEFAULT_OPENING_M,
    prefix: str = "",
) -> DescriptionParams:
    """The xacro arguments for ``model`` (default: the placeholder finger) with the finger
    faces ``opening_m`` apart; every link name starts with ``prefix``."""
    model = model if model is not None else FingerModel()
    if not (math.isfinite(opening_m) and opening_m > 0.0):
        raise ValueError(f"opening_m = {opening_m!r} must be a finite length > 0 m")
    if any(c.isspace() or c in "<>&\"'/" for c in prefix):
        raise ValueError(f"prefix {prefix!r} must not contain spaces, quotes, '/', '<>&'")
    g = model.geometry
    lower, upper = fold_angle_limits(model)
    return DescriptionParams(
        n_folds=int(g.n_folds),
        base_length=float(g.base_length),
        fold_pitch=float(g.fold_pitch),
        tip_length=float(g.tip_length),
        height=float(g.H_1),
        width=float(g.b),
        opening=float(opening_m),
        palm_thickness=2.0 * layout.PALM_RADIUS_M,
        fold_lower=lower,
        fold_upper=upper,
        fold_effort=float(model.fold_moment(model.domain.max_pressure_pa, 0.0)),
        fold_velocity=FOLD_VELOCITY_LIMIT_RAD_S,
        prefix=prefix,
    )


def render_urdf(params: DescriptionParams | None = None) -> str:
    """The URDF (XML text) for ``params`` (default: the placeholder finger)."""
    params = params if params is not None else description_params()
    doc = xacro.process_file(str(xacro_path()), mappings=params.mappings())
    return str(doc.toprettyxml(indent="  "))


def load_model(path: str | Path) -> FingerModel:
    """The finger model from a file: a calibration (``vel_gripper_model.calibration``'s
    YAML: its geometry and material), or a YAML or JSON mapping of ``FingerGeometry``
    fields (the NinjaFlex material; omitted fields keep the placeholder's values).
    ValueError naming the file if it is neither."""
    path = Path(path)
    try:
        doc: Any = yaml.safe_load(path.read_text())  # JSON is YAML too
    except (OSError, yaml.YAMLError) as exc:
        raise ValueError(f"{path}: cannot read a geometry ({exc})") from None
    if isinstance(doc, dict) and FORMAT_KEY in doc:
        return load_calibration(path).model()
    if isinstance(doc, dict) and isinstance(doc.get("geometry"), dict):
        doc = doc["geometry"]
    if not isinstance(doc, dict):
        raise ValueError(f"{path}: expected a mapping of FingerGeometry fields")
    known = {f.name for f in fields(FingerGeometry)}
    unknown = sorted(set(doc) - known)
    if unknown:
        raise ValueError(f"{path}: unknown FingerGeometry fields {unknown}; known: {sorted(known)}")
    try:
        return FingerModel(FingerGeometry(**doc))
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{path}: invalid geometry: {exc}") from None
