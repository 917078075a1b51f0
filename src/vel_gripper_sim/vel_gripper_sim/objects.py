"""Grasp objects as planar sections, their presets and a parser for object specs.

The gripper plane is the fingers' bending plane, so every object is its cross
section in that plane: a cylinder or ball is a circle, a plate, block or knife
a rectangle (width across the gripper, height along the fingers), and any other
contour a polygon. Masses are the paper's; sizes are not given in the paper and
are documented placeholders.

A spec is ``none`` (free bending), a preset name, or a YAML/JSON mapping, e.g.
``{shape: cylinder, diameter_m: 0.05, mass_kg: 0.2, friction: 0.8}``.

This module imports no ROS and no pymunk.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from typing import Any

import yaml

from vel_gripper_common.text import excerpt

SHAPES = ("cylinder", "ball", "plate", "block", "knife", "polygon")
ROUND_SHAPES = ("cylinder", "ball")
BOX_SHAPES = ("plate", "block", "knife")
#: Object size limits (m): above the largest the gripper cannot close on it.
MIN_SIZE_M = 1e-3
MAX_SIZE_M = 0.5
MAX_MASS_KG = 5.0
MAX_FRICTION = 2.0
MAX_POLYGON_VERTICES = 64


@dataclass(frozen=True)
class ObjectSpec:
    """A planar grasp object.

    shape: one of :data:`SHAPES`; mass_kg: mass (kg); friction: Coulomb
    coefficient against the finger; diameter_m for cylinder and ball;
    width_m (across the gripper) and height_m (along the fingers) for plate,
    block and knife; vertices_m for polygon (x, y pairs in m, any simple
    contour); depth_m: how far the object's centre sits below the finger mounts
    (m), None to let the scene choose.
    """

    shape: str
    mass_kg: float
    friction: float = 0.8
    diameter_m: float | None = None
    width_m: float | None = None
    height_m: float | None = None
    vertices_m: tuple[tuple[float, float], ...] = field(default_factory=tuple)
    depth_m: float | None = None
    name: str = ""

    def __post_init__(self) -> None:
        if self.shape not in SHAPES:
            raise ValueError(
                f"object shape {excerpt(self.shape)} is not one of {', '.join(SHAPES)}"
            )
        _check_range("mass_kg", self.mass_kg, 1e-4, MAX_MASS_KG)
        _check_range("friction", self.friction, 0.0, MAX_FRICTION)
        if self.shape in ROUND_SHAPES:
            _check_range("diameter_m", self.diameter_m, MIN_SIZE_M, MAX_SIZE_M)
        elif self.shape in BOX_SHAPES:
            _check_range("width_m", self.width_m, MIN_SIZE_M, MAX_SIZE_M)
            _check_range("height_m", self.height_m, MIN_SIZE_M, MAX_SIZE_M)
        else:
            self._check_polygon()
        if self.depth_m is not None:
            _check_range("depth_m", self.depth_m, 0.0, MAX_SIZE_M)

    def _check_polygon(self) -> None:
        n = len(self.vertices_m)
        if not 3 <= n <= MAX_POLYGON_VERTICES:
            raise ValueError(f"polygon has {n} vertices; it needs 3 to {MAX_POLYGON_VERTICES}")
        for v in self.vertices_m:
            for c in v:
                _check_range("polygon vertex coordinate", c, -MAX_SIZE_M, MAX_SIZE_M)
        if abs(polygon_area(self.vertices_m)) < MIN_SIZE_M**2:
            raise ValueError(f"polygon area {polygon_area(self.vertices_m):.3g} m^2 is degenerate")

    @property
    def min_radius_m(self) -> float:
        """Smallest radius of curvature of the outline (m); inf for straight faces."""
        if self.shape in ROUND_SHAPES:
            return float(self.diameter_m) / 2.0  # type: ignore[arg-type]
        return math.inf

    @property
    def extent_m(self) -> tuple[float, float]:
        """Bounding box (width across the gripper, height along the fingers) (m)."""
        if self.shape in ROUND_SHAPES:
            d = float(self.diameter_m)  # type: ignore[arg-type]
            return d, d
        if self.shape in BOX_SHAPES:
            return float(self.width_m), float(self.height_m)  # type: ignore[arg-type]
        xs = [v[0] for v in self.vertices_m]
        ys = [v[1] for v in self.vertices_m]
        return max(xs) - min(xs), max(ys) - min(ys)

    def to_dict(self) -> dict[str, Any]:
        """Plain mapping (JSON-safe), the inverse of :func:`parse_object_spec`."""
        d = {k: v for k, v in asdict(self).items() if v not in (None, (), "")}
        if "vertices_m" in d:
            d["vertices_m"] = [list(v) for v in self.vertices_m]
        return d


def _check_range(name: str, value: Any, lo: float, hi: float) -> None:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ValueError(f"object {name} = {excerpt(value)} must be a number in [{lo}, {hi}]")
    if not (math.isfinite(value) and lo <= value <= hi):
        raise ValueError(f"object {name} = {value!r} is outside [{lo}, {hi}]")


def polygon_area(vertices: Sequence[tuple[float, float]]) -> float:
    """Signed shoelace area (m^2), positive counter-clockwise."""
    n = len(vertices)
    return 0.5 * sum(
        vertices[i][0] * vertices[(i + 1) % n][1] - vertices[(i + 1) % n][0] * vertices[i][1]
        for i in range(n)
    )


#: The paper's grasp objects (Fig. grasping) as planar sections. Masses from
#: the paper; sizes are placeholders (the paper gives none).
PRESETS: dict[str, ObjectSpec] = {
    "plate_22g": ObjectSpec("plate", 0.022, 0.8, width_m=0.004, height_m=0.12, name="plate_22g"),
    "knife_78g": ObjectSpec("knife", 0.078, 0.8, width_m=0.012, height_m=0.2, name="knife_78g"),
    "block_202g": ObjectSpec("block", 0.202, 0.8, width_m=0.05, height_m=0.06, name="block_202g"),
    "block_207g": ObjectSpec("block", 0.207, 0.8, width_m=0.045, height_m=0.07, name="block_207g"),
    "spray_bottle_435g": ObjectSpec(
        "cylinder", 0.435, 0.8, diameter_m=0.06, name="spray_bottle_435g"
    ),
    "ball_60mm": ObjectSpec("ball", 0.05, 0.8, diameter_m=0.06, name="ball_60mm"),
    "cylinder_40mm": ObjectSpec("cylinder", 0.1, 0.8, diameter_m=0.04, name="cylinder_40mm"),
}
SPEC_KEYS = frozenset(ObjectSpec.__dataclass_fields__)
#: Longest spec accepted (characters): a 200-vertex polygon fits in about 8,000.
MAX_SPEC_CHARS = 16_384
#: Deepest nesting of a spec: the mapping, vertices_m, one [x, y] pair.
MAX_SPEC_DEPTH = 3


def _check_yaml_shape(text: str) -> None:
    """Refuse aliases and deep nesting from the event stream, before anything is built.

    The event parser is iterative, while PyYAML's constructor recurses (600 levels raised
    RecursionError and killed the node), and aliases expand
    exponentially (248 bytes made a 39 MB refusal). A spec needs neither.
    """
    depth = 0
    for event in yaml.parse(text, Loader=yaml.SafeLoader):
        if isinstance(event, yaml.AliasEvent) or getattr(event, "anchor", None):
            raise ValueError("object spec: YAML anchors and aliases are not allowed")
        if isinstance(event, yaml.CollectionStartEvent):
            depth += 1
            if depth > MAX_SPEC_DEPTH:
                raise ValueError(
                    f"object spec is nested deeper than {MAX_SPEC_DEPTH} levels "
                    "(a mapping, vertices_m, [x, y] pairs)"
                )
        elif isinstance(event, yaml.CollectionEndEvent):
            depth -= 1


def parse_object_spec(text: str) -> ObjectSpec | None:
    """Parse ``none``, a preset name or a YAML mapping; ValueError says what is wrong."""
    stripped = text.strip()
    if stripped.lower() in ("", "none"):
        return None
    if stripped in PRESETS:
        return PRESETS[stripped]
    if len(stripped) > MAX_SPEC_CHARS:
        raise ValueError(
            f"object spec {excerpt(stripped)} is longer than {MAX_SPEC_CHARS} characters"
        )
    try:
        _check_yaml_shape(stripped)
        data = yaml.safe_load(stripped)
    except yaml.YAMLError as exc:
        raise ValueError(f"object spec {excerpt(text)} is not valid YAML: {exc}") from exc
    if not isinstance(data, dict):
        raise ValueError(
            f"object spec {excerpt(text)} is neither 'none', a preset ({', '.join(PRESETS)}) "
            "nor a mapping like {shape: cylinder, diameter_m: 0.05, mass_kg: 0.2}"
        )
    return object_from_mapping(data)


def object_from_mapping(data: dict[str, Any]) -> ObjectSpec:
    """Build an :class:`ObjectSpec` from a mapping; unknown keys are an error."""
    unknown = sorted(set(data) - SPEC_KEYS)
    if unknown:
        raise ValueError(f"object spec has unknown keys {unknown}; known: {sorted(SPEC_KEYS)}")
    if "shape" not in data or "mass_kg" not in data:
        raise ValueError(f"object spec {excerpt(data)} needs at least 'shape' and 'mass_kg'")
    kwargs = dict(data)
    if "vertices_m" in kwargs:
        verts = kwargs["vertices_m"]
        if not isinstance(verts, list | tuple) or not all(
            isinstance(v, list | tuple) and len(v) == 2 for v in verts
        ):
            raise ValueError(f"object vertices_m = {excerpt(verts)} must be a list of [x, y] pairs")
        kwargs["vertices_m"] = tuple((v[0], v[1]) for v in verts)
    return ObjectSpec(**kwargs)
