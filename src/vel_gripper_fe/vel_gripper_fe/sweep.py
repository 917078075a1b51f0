"""Sweeps of FE solves over ``dask.distributed``, cached on disk under a hash of the inputs.

By default a sweep starts an embedded ``LocalCluster`` (worker processes, one thread each);
``scheduler_address`` sends it to a running scheduler instead (``dask scheduler`` on one
machine, ``dask worker ADDRESS`` on the others, each with this package installed). Every
case's result is written to ``cache_dir/<key>.json`` as it arrives, where the key is the
SHA-256 of the case's inputs (geometry, pressures, lock, mesh, solver options, material) and
of the versions that can change its answer (felupe, tensortrax, this package, the cache
format), so a rerun of a finished sweep solves nothing, and an interrupted one resumes.
Failed solves (Newton, contact) are results too and are cached the same way; an
exception on a worker (a bug, not a physics outcome) is raised, never cached.
"""

from __future__ import annotations

import hashlib
import json
import os
import sys
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from importlib.metadata import version
from pathlib import Path
from typing import Any

import numpy as np

from vel_gripper_model import NINJAFLEX, FingerGeometry, MooneyRivlin

from .mesh import MeshOptions
from .solve import FEResult, SolverOptions, solve_bending

#: Bumped whenever the stored JSON or the meaning of a result changes.
CACHE_FORMAT = 1
#: Where results go without ``cache_dir``: ``$VEL_GRIPPER_FE_CACHE`` or ~/.cache/vel_gripper_fe.
CACHE_ENV = "VEL_GRIPPER_FE_CACHE"
#: How long to wait for a scheduler or an embedded cluster to come up (s).
CONNECT_TIMEOUT_S = 60.0
#: Thread caps for BLAS/OpenMP in the embedded cluster's workers (one solve per core).
_WORKER_ENV = {"OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}


@dataclass(frozen=True)
class SweepCase:
    """One FE solve: what ``solve_bending`` takes."""

    geometry: FingerGeometry
    pressures_pa: tuple[float, ...]
    locked_folds: int = 0
    mesh: MeshOptions = field(default_factory=MeshOptions)
    options: SolverOptions = field(default_factory=SolverOptions)
    material: MooneyRivlin = NINJAFLEX


@dataclass(frozen=True)
class SweepReport:
    """Results in the order of the cases, with how many were solved and how many read."""

    results: tuple[FEResult, ...]
    computed: int
    cached: int
    wall_s: float


def default_cache_dir() -> Path:
    env = os.environ.get(CACHE_ENV)
    return Path(env) if env else Path.home() / ".cache" / "vel_gripper_fe"


def _versions() -> dict[str, str]:
    return {d: version(d) for d in ("felupe", "tensortrax", "vel_gripper_fe")}


def _material_doc(m: MooneyRivlin) -> dict[str, Any]:
    return {"name": m.name, "constants_pa": {f"C{p}{q}": c for (p, q), c in m.constants_pa.items()}}


def _mesh_doc(mesh: MeshOptions) -> dict[str, Any]:
    """The mesh's fields, without ``grading`` when it is off: a uniform mesh keeps the key
    it had before grading existed, so its cached results stay valid."""
    doc = asdict(mesh)
    if doc["grading"] == 0.0:
        del doc["grading"]
    return doc


def geometry_doc(g: FingerGeometry) -> dict[str, Any]:
    """The geometry's fields, without ``tip_cap_thickness_m`` when it is None (the cap is
    t_w): a finger without its own cap keeps the key it had before the field existed."""
    doc = asdict(g)
    if doc["tip_cap_thickness_m"] is None:
        del doc["tip_cap_thickness_m"]
    return doc


def case_key(case: SweepCase) -> str:
    """SHA-256 of the case's inputs and of the versions that can change its answer."""
    doc = {
        "format": CACHE_FORMAT,
        "versions": _versions(),
        "geometry": geometry_doc(case.geometry),
        "pressures_pa": [float(p) for p in case.pressures_pa],
        "locked_folds": int(case.locked_folds),
        "mesh": _mesh_doc(case.mesh),
        "options": asdict(case.options),
        "material": _material_doc(case.material),
    }
    text = json.dumps(doc, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


def result_to_json(r: FEResult) -> dict[str, Any]:
    """A JSON-safe dict (NaN as null) that :func:`result_from_json` reads back."""

    def arr(a: np.ndarray) -> Any:
        return [
            None if isinstance(v, float) and not np.isfinite(v) else v for v in a.ravel().tolist()
        ]

    return {
        "geometry": geometry_doc(r.geometry),
        "mesh": asdict(r.mesh),
        "options": asdict(r.options),
        "locked_folds": r.locked_folds,
        "pressures_pa": r.pressures_pa.tolist(),
        "tip_angle_rad": arr(r.tip_angle_rad),
        "fold_angles_rad": arr(r.fold_angles_rad),
        "min_gap_m": arr(r.min_gap_m),
        "converged": r.converged.tolist(),
        "newton_iterations": r.newton_iterations.tolist(),
        "dofs": r.dofs,
        "wall_s": r.wall_s,
        "cpu_s": r.cpu_s,
        "linear_solver": r.linear_solver,
        "last_converged_pressure_pa": r.last_converged_pressure_pa,
        "status": r.status,
        "message": r.message,
        "contact_pressure_pa": r.contact_pressure_pa,
        "contact_fold": r.contact_fold,
    }


def result_from_json(d: dict[str, Any]) -> FEResult:
    """Inverse of :func:`result_to_json`."""
    g = FingerGeometry(**d["geometry"])
    n_p = len(d["pressures_pa"])

    def arr(v: list[Any], shape: tuple[int, ...]) -> np.ndarray:
        return np.array([np.nan if x is None else x for x in v], dtype=float).reshape(shape)

    return FEResult(
        geometry=g,
        mesh=MeshOptions(**d["mesh"]),
        locked_folds=int(d["locked_folds"]),
        pressures_pa=np.array(d["pressures_pa"], dtype=float),
        tip_angle_rad=arr(d["tip_angle_rad"], (n_p,)),
        fold_angles_rad=arr(d["fold_angles_rad"], (n_p, g.n_folds)),
        min_gap_m=arr(d["min_gap_m"], (n_p, g.n_folds)),
        converged=np.array(d["converged"], dtype=bool),
        newton_iterations=np.array(d["newton_iterations"], dtype=int),
        dofs=int(d["dofs"]),
        wall_s=float(d["wall_s"]),
        last_converged_pressure_pa=float(d["last_converged_pressure_pa"]),
        status=str(d["status"]),
        message=str(d["message"]),
        contact_pressure_pa=d["contact_pressure_pa"],
        contact_fold=d["contact_fold"],
        options=SolverOptions(**d["options"]),
        cpu_s=float(d["cpu_s"]),
        linear_solver=str(d["linear_solver"]),
    )


def solve_case(case: SweepCase) -> dict[str, Any]:
    """Solve one case (on a worker); the result as JSON-safe data."""
    r = solve_bending(
        case.geometry,
        list(case.pressures_pa),
        case.locked_folds,
        mesh=case.mesh,
        material=case.material,
        options=case.options,
    )
    return result_to_json(r)


class ResultCache:
    """One JSON file per case under ``root``, named by :func:`case_key`."""

    def __init__(self, root: Path | str) -> None:
        self.root = Path(root)

    def path(self, key: str) -> Path:
        return self.root / f"{key}.json"

    def get(self, key: str) -> FEResult | None:
        p = self.path(key)
        if not p.is_file():
            return None
        return result_from_json(json.loads(p.read_text()))

    def put(self, key: str, doc: dict[str, Any]) -> None:
        self.root.mkdir(parents=True, exist_ok=True)
        tmp = self.path(key).with_suffix(".tmp")
        tmp.write_text(json.dumps(doc))
        tmp.replace(self.path(key))  # atomic: a killed sweep leaves no half file


def _client(scheduler_address: str | None, n_workers: int) -> tuple[Any, Any]:
    """(client, cluster or None): the given scheduler, or an embedded LocalCluster."""
    from distributed import Client, LocalCluster  # noqa: PLC0415 - only when solving

    if scheduler_address is not None:
        return Client(scheduler_address, timeout=CONNECT_TIMEOUT_S), None
    cluster = LocalCluster(
        n_workers=n_workers,
        threads_per_worker=1,
        processes=True,
        dashboard_address=None,
        env=dict(_WORKER_ENV),
    )
    return Client(cluster, timeout=CONNECT_TIMEOUT_S), cluster


def run_sweep(
    cases: Sequence[SweepCase],
    *,
    cache_dir: Path | str | None = None,
    scheduler_address: str | None = None,
    n_workers: int = 1,
    progress: bool = True,
) -> SweepReport:
    """Solve every case not in the cache on the cluster; results in the cases' order.

    ``n_workers`` sizes the embedded LocalCluster (ignored with ``scheduler_address``);
    each FE solve takes about 1 GB at 30k DOFs, so on a small machine keep it at 1-2.
    """
    if isinstance(n_workers, bool) or not isinstance(n_workers, int) or n_workers < 1:
        raise ValueError(f"n_workers = {n_workers!r} must be an int >= 1")
    for c in cases:
        if not isinstance(c, SweepCase):
            raise TypeError(f"case {c!r} is not a SweepCase")
    t0 = time.perf_counter()
    cache = ResultCache(cache_dir if cache_dir is not None else default_cache_dir())
    keys = [case_key(c) for c in cases]
    found: dict[str, FEResult] = {}
    for k in keys:
        if k not in found and (hit := cache.get(k)) is not None:
            found[k] = hit
    todo = {k: c for k, c in zip(keys, cases, strict=True) if k not in found}
    if todo:
        _compute(todo, cache, found, scheduler_address, n_workers, progress)
    results = tuple(found[k] for k in keys)
    return SweepReport(results, len(todo), len(keys) - len(todo), time.perf_counter() - t0)


def _compute(
    todo: dict[str, SweepCase],
    cache: ResultCache,
    found: dict[str, FEResult],
    scheduler_address: str | None,
    n_workers: int,
    progress: bool,
) -> None:
    from distributed import as_completed  # noqa: PLC0415
    from tqdm import tqdm  # noqa: PLC0415

    client, cluster = _client(scheduler_address, min(n_workers, len(todo)))
    try:
        futures = {
            client.submit(solve_case, c, key=f"fe-{k}", pure=False): k for k, c in todo.items()
        }
        bar = tqdm(
            total=len(futures), desc="FE solves", unit="case", disable=not progress, file=sys.stderr
        )
        with bar:
            for fut in as_completed(futures):
                doc = fut.result()  # a worker exception is raised here, not cached
                k = futures[fut]
                cache.put(k, doc)
                found[k] = result_from_json(doc)
                bar.update(1)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
