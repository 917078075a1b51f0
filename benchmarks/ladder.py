"""The whole fidelity ladder on one chart: speed against accuracy (issue 29 item 6).

It reads the result files the other benchmarks wrote (``model.json``, ``sim.json``,
``quasi_static.json``, ``fe.json``) and reruns nothing: an FE solve takes minutes. Two panels:

- **free bending**: cost per answer (wall s for one settled tip angle at one pressure)
  against the tip-angle error, filled markers against the model's exact equilibrium
  (``FingerModel.angle``, the reference the sim's 1 % goal is stated against), open markers
  against the finest FE mesh (the physical reference; placeholder geometry, mesh not
  converged, as ``fe.json`` says);
- **hold**: the pull-out ramp (30 mm cylinder, tip mode, pulled to 10 N), the one contact
  scene with a figure under every contact fidelity (quasi-static, dynamic adaptive, fixed
  and fine, MuJoCo): real-time factor against the worst per-finger normal-force error
  against the dynamic fine run of ``quasi_static.json``.

The table adds one pull-out answer per case of ``quasi_static.json`` (quasi-static against
the lab's dynamic search: wall time and force difference; goal <= 50 ms, 2 %).

Every point records the result file and run it came from (the file's machine, its quick
flag, the commit that last wrote it and whether the working copy differs): the chart mixes
runs and says so. A figure a result file lacks is listed as missing, never invented.
``--table`` prints the speed table of ``docs/performance.md``; ``--update-doc`` rewrites it.
"""

from __future__ import annotations

import ast
import datetime
import json
import math
import subprocess
import sys
from pathlib import Path
from typing import Any

from _common import RESULTS, ROOT, argument_parser, parse_args, write_results

SOURCES = ("model", "sim", "quasi_static", "fe")
DOC = ROOT / "docs" / "performance.md"
TABLE_BEGIN = "<!-- ladder-table:begin -->\n"
TABLE_END = "<!-- ladder-table:end -->"
#: Errors below these are drawn at the floor (the log axis cannot show 0).
FLOOR_PCT = {"free_bending": 1e-13, "hold": 1e-3}
HOLD_SCENE = "pull-out ramp"
GOAL_ERROR_PCT = 1.0  # free-bending error and hold normal-force error (issue 14, 29)
GOAL_POSITION_MM = 0.5
GOAL_SPEEDUP = 100.0
AIM_SPEEDUP = 1000.0
GOAL_OVER_MUJOCO = 10.0
FE_MESH_FINE = "h3.0w2"
FE_MESH_COARSE = "h3.0w1"


def _git(*args: str) -> str:
    try:
        out = subprocess.run(
            ["git", "-C", str(ROOT), *args], capture_output=True, text=True, timeout=10, check=False
        )
    except (OSError, subprocess.TimeoutExpired):
        return ""
    return out.stdout.strip()


def provenance(path: Path, doc: dict[str, Any], *, committed: bool = False) -> dict[str, Any]:
    """Which run a result file holds: its machine and quick flag, its commit, its mtime."""
    rel = str(path.relative_to(ROOT))
    if committed:  # read from HEAD: the working copy does not matter
        log = _git("log", "-1", "--format=%h %cI", "HEAD", "--", rel).split()
        machine = doc.get("machine", {})
        return {
            "file": rel,
            "read_from": "HEAD",
            "machine": f"{machine.get('cpu_count', '?')} x {machine.get('cpu_model', '?')}",
            "quick": doc.get("quick"),
            "timestamp": "none in the file; the commit date stands for it",
            "commit": log[0] if log else None,
            "commit_date_utc": log[1] if len(log) > 1 else None,
            "working_copy_differs": False,
        }
    log = _git("log", "-1", "--format=%h %cI", "--", rel).split()
    mtime = datetime.datetime.fromtimestamp(path.stat().st_mtime, tz=datetime.UTC)
    machine = doc.get("machine", {})
    return {
        "file": rel,
        "machine": f"{machine.get('cpu_count', '?')} x {machine.get('cpu_model', '?')}",
        "quick": doc.get("quick"),
        "timestamp": "none in the file; the commit date and mtime stand for it",
        "commit": log[0] if log else None,
        "commit_date_utc": log[1] if len(log) > 1 else None,
        "working_copy_differs": bool(_git("status", "--porcelain", "--", rel)),
        "mtime_utc": mtime.isoformat(timespec="seconds"),
    }


def load_sources(
    results: Path, *, committed: bool = False
) -> tuple[dict[str, Any], dict[str, Any]]:
    """The result files that exist, and their provenance (a missing file is recorded).

    ``committed`` reads each file as HEAD has it (another run may be rewriting one).
    """
    docs: dict[str, Any] = {}
    prov: dict[str, Any] = {}
    for name in SOURCES:
        path = results / f"{name}.json"
        if committed:
            rel = str(path.resolve().relative_to(ROOT))
            text = _git("show", f"HEAD:{rel}")
            if not text:
                prov[name] = {"file": rel, "read_from": "HEAD", "missing": True}
                continue
            docs[name] = json.loads(text)
            prov[name] = provenance(path.resolve(), docs[name], committed=True)
            continue
        if not path.exists():
            prov[name] = {"file": str(path), "missing": True}
            continue
        docs[name] = json.loads(path.read_text())
        prov[name] = provenance(path.resolve(), docs[name])
    return docs, prov


def sim_seconds_per_answer() -> float:
    """Sim seconds per settled free-bending answer in sim.py's protocol (hold + final hold).

    Read from sim.py's source (``PROTOCOL``, ``FINAL_HOLD_S``), not imported: sim.py pulls in
    pymunk and MuJoCo, and its constants are literals.
    """
    consts: dict[str, Any] = {}
    for node in ast.parse((ROOT / "benchmarks" / "sim.py").read_text()).body:
        target = node.targets[0] if isinstance(node, ast.Assign) else None
        if isinstance(target, ast.Name) and target.id in ("PROTOCOL", "FINAL_HOLD_S"):
            consts[target.id] = ast.literal_eval(node.value)
    holds = [hold for _, hold in consts["PROTOCOL"]]
    return sum(holds) / len(holds) + float(consts["FINAL_HOLD_S"])


def _point(fidelity: str, label: str, source: str, **fields: Any) -> dict[str, Any]:
    return {"fidelity": fidelity, "label": label, "source": source, "main": True, **fields}


def _model_points(model: dict[str, Any], angle_130_rad: float) -> list[dict[str, Any]]:
    acc = model["accuracy_vs_time"]
    n = model["sizes"]["n_pressures"]
    out = []
    for i, row in enumerate(acc["rows"]):
        p = _point(
            "energy model",
            row["method"],
            "model",
            cost_s=row["median_s"] / n,
            error_pct=100.0 * row["max_abs_dtheta_rad"] / angle_130_rad,
            error_vs="the model's equilibrium (exact solve; max |dtheta| over 0..130 kPa, "
            "% of the 130 kPa angle)",
        )
        p["main"] = i == 0  # the default solver (FingerModel.angle_map's)
        out.append(p)
    return out


def _sim_free_points(sim: dict[str, Any], per_answer_s: float) -> list[dict[str, Any]]:
    stable = [r for r in sim["free_bending_sweep"] if r["stable"] and r["inertia_scale"] == 1.0]
    fine = min(stable, key=lambda r: (r["dt_s"], -r["segments_per_fold"], -r["iterations"]))
    vs = "the model's equilibrium (FingerModel.angle; settled, max over 130 and 50 kPa)"
    out = [
        _point(
            "dynamic fixed",
            f"k {r['segments_per_fold']}, dt {1e6 * r['dt_s']:.0f} us, {r['iterations']} it",
            "sim",
            cost_s=r["wall_per_sim_s"] * per_answer_s,
            error_pct=r["error_pct"],
            error_vs=vs,
            main=False,
        )
        for r in stable
        if r is not fine
    ]
    out.append(
        _point(
            "dynamic fine",
            f"k {fine['segments_per_fold']}, dt {1e6 * fine['dt_s']:.0f} us, "
            f"{fine['iterations']} it (the sweep's finest)",
            "sim",
            cost_s=fine["wall_per_sim_s"] * per_answer_s,
            error_pct=fine["error_pct"],
            error_vs=vs,
        )
    )
    default = sim["default_scene"][0]
    out.append(
        _point(
            "dynamic adaptive",
            f"default scene, inertia x{default['inertia_scale']:g}, adaptive rule",
            "sim",
            cost_s=default["wall_per_sim_s"] * per_answer_s,
            error_pct=default["free_bending_error_pct"],
            error_vs=vs,
            speedup_vs_real_time=default["speedup_vs_real_time"],
        )
    )
    within = [r for r in sim["peer_mujoco"] if r["mujoco_stable"] and r["mujoco_error_pct"] <= 1]
    for r in within:
        out.append(
            _point(
                "MuJoCo",
                f"k {r['segments_per_fold']}, {r['dt_fraction_of_bound']:g} x pymunk's bound",
                "sim",
                cost_s=r["mujoco_wall_per_sim_s"] * per_answer_s,
                error_pct=r["mujoco_error_pct"],
                error_vs=vs,
                main=r is min(within, key=lambda q: q["mujoco_wall_per_sim_s"]),
            )
        )
    return out


def _fe_points(fe: dict[str, Any], model_in_fe: bool) -> tuple[list[dict[str, Any]], list[str]]:
    """FE levels and the model against the finest FE mesh, all free (0 locked folds)."""
    vs = f"FE {FE_MESH_FINE}, 0 locked (max over 10-130 kPa)"
    notes = []
    out = []
    runs = {(r["mesh"], r["locked_folds"]): r for r in fe["fe"]}
    pair = next(
        (
            p
            for p in fe["convergence"]["pairs"]
            if p["locked_folds"] == 0 and p["fine"] == FE_MESH_FINE
        ),
        None,
    )
    for mesh in (FE_MESH_COARSE, FE_MESH_FINE):
        run = runs.get((mesh, 0))
        if run is None:
            notes.append(f"fe.json has no {mesh} run at 0 locked folds")
            continue
        answered = sum(1 for t in run["tip_deg"] if isinstance(t, int | float) and math.isfinite(t))
        is_ref = mesh == FE_MESH_FINE
        out.append(
            _point(
                "FE",
                f"{mesh}, {run['dofs']} DOFs" + (" (the reference)" if is_ref else ""),
                "fe",
                cost_s=run["wall_s"] / max(answered, 1),
                error_pct=None if is_ref else (pair or {}).get("max_change_pct"),
                error_vs="none: no finer mesh"
                if is_ref
                else vs + f", up to {pair and pair['up_to_kpa']} kPa",
                reference=is_ref,
                open_marker=True,
            )
        )
    if model_in_fe:
        curve = next(c for c in fe["model"]["curves"] if c["locked_folds"] == 0)
        for key, what in (
            ("errors_paper", "alpha 1.75 (paper)"),
            ("errors_fit", "alpha fitted to FE"),
        ):
            out.append(
                _point(
                    "energy model",
                    f"{what}, against FE",
                    "fe",
                    cost_s=None,  # the model's own cost, from model.json, is drawn at its row
                    error_pct=curve[key]["max_pct"],
                    error_vs=vs,
                    open_marker=True,
                    main=key == "errors_paper",
                )
            )
    return out, notes


def _ramp_row(rows: list[dict[str, Any]], rule: str) -> dict[str, Any] | None:
    return next((r for r in rows if r["scene"] == HOLD_SCENE and r.get("rule") == rule), None)


def _force_error_pct(forces: list[float], reference: list[float]) -> float:
    return max(100.0 * abs(f - r) / abs(r) for f, r in zip(forces, reference, strict=True))


def _hold_points(docs: dict[str, Any]) -> tuple[list[dict[str, Any]], list[tuple[str, str]]]:
    out: list[dict[str, Any]] = []
    notes: list[tuple[str, str]] = []
    qs_doc = docs.get("quasi_static")
    scene = (
        next((s for s in qs_doc["contact_scenes"] if s["scene"] == HOLD_SCENE), None)
        if qs_doc
        else None
    )
    vs = "dynamic fine of quasi_static.json's run (worst finger's normal force)"
    if scene is None or not scene.get("quasi_static"):
        notes.append(("quasi-static", f"quasi_static.json has no quasi-static {HOLD_SCENE} figure"))
    else:
        ref, qs = scene["reference"], scene["quasi_static"]
        res = ref["resolution"]
        out.append(
            _point(
                "dynamic fine",
                f"k {res['segments_per_fold']}, dt {1e6 * res['dt_s']:.0f} us, "
                f"{res['iterations']} it (the reference)",
                "quasi_static",
                speedup_vs_real_time=ref["speedup_vs_real_time"],
                error_pct=None,
                position_error_mm=None,
                error_vs="none: it is the reference",
                reference=True,
            )
        )
        out.append(
            _point(
                "quasi-static",
                f"{qs['load_steps']} load steps, chunk stride {qs['chunk_stride']}",
                "quasi_static",
                speedup_vs_real_time=qs["speedup_vs_real_time"],
                speedup_vs_real_time_cpu=qs.get("speedup_vs_real_time_cpu"),
                error_pct=max(scene["finger_force_error_pct"]),
                position_error_mm=scene["object_position_error_mm"],
                error_vs=vs,
            )
        )
        mj = (qs_doc.get("friction_study") or {}).get("mujoco_ramp", {}).get("fastest")
        if mj is None:
            notes.append(("MuJoCo", f"quasi_static.json has no MuJoCo {HOLD_SCENE} run"))
        else:
            out.append(
                _point(
                    "MuJoCo",
                    f"fastest within bound: dt {1e6 * mj['resolution']['dt_s']:.0f} us, "
                    f"{mj['resolution']['iterations']} it",
                    "quasi_static",
                    speedup_vs_real_time=mj["speedup_vs_real_time"],
                    error_pct=_force_error_pct(
                        mj["finger_normal_force_n"], ref["finger_normal_force_n"]
                    ),
                    position_error_mm=1e3 * math.dist(mj["object_xy_m"], ref["object_xy_m"]),
                    error_vs=vs + " (MuJoCo's bound is against its own fine run)",
                    error_vs_own_reference_pct=_force_error_pct(
                        mj["finger_normal_force_n"],
                        qs_doc["friction_study"]["mujoco_ramp"]["reference"][
                            "finger_normal_force_n"
                        ],
                    ),
                )
            )
    sim = docs.get("sim")
    rows = sim["contact_scenes"]["rows"] if sim else []
    if (first := _ramp_row(rows, "adaptive") or _ramp_row(rows, "fixed")) is not None:
        res = first["reference"]["resolution"]
        out.append(
            _point(
                "dynamic fine",
                f"k {res['segments_per_fold']}, dt {1e6 * res['dt_s']:.0f} us, "
                f"{res['iterations']} it (sim.json's reference)",
                "sim",
                speedup_vs_real_time=first["reference"]["speedup_vs_real_time"],
                error_pct=None,
                position_error_mm=None,
                error_vs="none: it is sim.json's reference",
                reference=True,
            )
        )
    for rule, fidelity in (("adaptive", "dynamic adaptive"), ("fixed", "dynamic fixed")):
        row = _ramp_row(rows, rule)
        if row is None:
            notes.append((fidelity, f"sim.json has no {rule} {HOLD_SCENE} row"))
            continue
        out.append(
            _point(
                fidelity,
                f"{rule} rule",
                "sim",
                speedup_vs_real_time=row["speedup_vs_real_time"],
                error_pct=row["normal_force_error_pct"],
                position_error_mm=row["object_position_error_mm"],
                error_vs="dynamic fine of sim.json's run (another run than quasi_static.json's)",
            )
        )
    return out, notes


GOAL_PULL_OUT_MS = 50.0
GOAL_PULL_OUT_ERROR_PCT = 2.0


def _pull_out_points(qs_doc: dict[str, Any]) -> list[dict[str, Any]]:
    """One pull-out answer (the force at which the object leaves), quasi-static and dynamic."""
    out = []
    for r in qs_doc["pull_out"]:
        case = f"{r['diameter_mm']:g} mm, {r['pressure_kpa']:g} kPa, {r['mode']}"
        out.append(
            _point(
                "quasi-static",
                case,
                "quasi_static",
                cost_s=1e-3 * r["quasi_static_wall_ms"],
                error_pct=abs(r["error_pct"]),
                error_vs="the lab's dynamic pull-out (quasi_static.json)",
            )
        )
        out.append(
            _point(
                "dynamic (the lab's)",
                case,
                "quasi_static",
                cost_s=1e-3 * r["dynamic_wall_ms"],
                error_pct=None,
                error_vs="none: it is the comparison",
                reference=True,
            )
        )
    return out


def _read_guarded(
    docs: dict[str, Any], source: str, read: Any
) -> tuple[list[dict[str, Any]], list[str]]:
    """``read(docs[source])``; a missing file or a figure the file lacks becomes a reason."""
    if source not in docs:
        return [], [f"no {source}.json"]
    try:
        pts, notes = read(docs[source])
    except (KeyError, TypeError, ValueError, StopIteration) as exc:
        return [], [f"{source}.json lacks a figure this chart reads ({exc!r})"]
    return pts, list(notes)


def build(docs: dict[str, Any], angle_130_rad: float, per_answer_s: float) -> dict[str, Any]:
    """Every point of both panels from the loaded result files; what is missing, and why."""
    missing: list[dict[str, str]] = []
    free: list[dict[str, Any]] = []
    readers: list[tuple[str, tuple[str, ...], Any]] = [
        ("model", ("energy model",), lambda d: (_model_points(d, angle_130_rad), [])),
        (
            "sim",
            ("dynamic adaptive", "dynamic fine", "MuJoCo"),
            lambda d: (_sim_free_points(d, per_answer_s), []),
        ),
        ("fe", ("FE",), lambda d: _fe_points(d, model_in_fe=True)),
    ]
    for source, fidelities, read in readers:
        pts, whys = _read_guarded(docs, source, read)
        free += pts
        missing += [
            {"panel": "free_bending", "fidelity": f, "why": why} for why in whys for f in fidelities
        ]
    missing.append(
        {
            "panel": "free_bending",
            "fidelity": "quasi-static",
            "why": "quasi_static.json has no free-bending figure (its scenes all have contact)",
        }
    )
    missing.append(
        {
            "panel": "free_bending",
            "fidelity": "dynamic, MuJoCo against FE",
            "why": "no file compares them with FE; they reproduce the model to ~1e-5 %, "
            "so they would carry the model's error against FE",
        }
    )
    model_cost = next((p["cost_s"] for p in free if p["source"] == "model" and p["main"]), None)
    for p in free:
        if p["fidelity"] == "energy model" and p["source"] == "fe" and model_cost is not None:
            p["cost_s"] = model_cost
            p["cost_from"] = "model.json (the default solver's row)"
    try:
        hold, notes = _hold_points(docs)
    except (KeyError, TypeError, ValueError, StopIteration) as exc:
        hold, notes = [], [("every contact fidelity", f"a result file lacks {exc!r}")]
    missing += [{"panel": "hold", "fidelity": f, "why": why} for f, why in notes]
    missing.append({"panel": "hold", "fidelity": "energy model", "why": "the model has no contact"})
    missing.append({"panel": "hold", "fidelity": "FE", "why": "fe.json has free bending only"})
    pull_out, whys = _read_guarded(docs, "quasi_static", lambda d: (_pull_out_points(d), []))
    missing += [{"panel": "pull_out", "fidelity": "quasi-static", "why": w} for w in whys]
    ladder = {"free_bending": free, "hold": hold, "pull_out": pull_out, "missing": missing}
    ladder["cheapest_within_goals"] = cheapest_within_goals(ladder)
    return ladder


def cheapest_within_goals(ladder: dict[str, Any]) -> dict[str, Any]:
    """Per panel and reference: the cheapest measured point within the error goals."""
    out: dict[str, Any] = {}
    for panel, cost_key, sign in (
        ("free_bending", "cost_s", 1.0),
        ("hold", "speedup_vs_real_time", -1.0),
    ):
        groups: dict[str, list[dict[str, Any]]] = {}
        for p in ladder[panel]:
            if p.get("reference") or p.get("error_pct") is None or p.get(cost_key) is None:
                continue
            groups.setdefault(p["error_vs"].split(" (")[0].split(",")[0], []).append(p)
        for vs, pts in groups.items():
            ok = [
                p
                for p in pts
                if p["error_pct"] <= GOAL_ERROR_PCT
                and (p.get("position_error_mm") or 0.0) <= GOAL_POSITION_MM
            ]
            best = min(ok, key=lambda p: sign * p[cost_key]) if ok else None
            out[f"{panel} vs {vs}"] = (
                {"fidelity": best["fidelity"], "label": best["label"], cost_key: best[cost_key]}
                if best
                else {"fidelity": None, "why": f"no point within {GOAL_ERROR_PCT} %"}
            )
    return out


def _fmt_cost(s: float | None) -> str:
    if s is None:
        return "-"
    for unit, scale in (("s", 1.0), ("ms", 1e-3), ("us", 1e-6), ("ns", 1e-9)):
        if s >= scale:
            return f"{s / scale:.3g} {unit}"
    return f"{s / 1e-9:.2g} ns"


def _fmt_err(p: dict[str, Any]) -> str:
    if p.get("reference"):
        return "reference"
    e = p.get("error_pct")
    if e is None:
        return "not in the file"
    text = f"{e:.2g} %"
    if p.get("position_error_mm") is not None:
        text += f", {p['position_error_mm']:.2g} mm"
    return text


def table_markdown(ladder: dict[str, Any]) -> str:
    """The speed table of docs/performance.md, from ladder.json only."""
    lines = [
        "| panel | fidelity | setting | cost per answer | real-time factor | error | against |",
        "|---|---|---|---|---|---|---|",
    ]
    panels = (
        ("free_bending", "free bending"),
        ("hold", f"hold ({HOLD_SCENE})"),
        (
            "pull_out",
            f"pull-out answer (goal <= {GOAL_PULL_OUT_MS:g} ms, {GOAL_PULL_OUT_ERROR_PCT:g} %)",
        ),
    )
    for panel, title in panels:
        for p in ladder.get(panel, []):
            if not p["main"] or (p.get("cost_s") is None and p.get("speedup_vs_real_time") is None):
                continue
            rtf = p.get("speedup_vs_real_time")
            lines.append(
                f"| {title} | {p['fidelity']} | {p['label']} | {_fmt_cost(p.get('cost_s'))} | "
                f"{f'{rtf:.3g}x' if rtf else '-'} | {_fmt_err(p)} | "
                f"{p['error_vs'].split(' (')[0]} (`{p['source']}.json`) |"
            )
    for m in ladder["missing"]:
        lines.append(
            f"| {m['panel'].replace('_', ' ')} | {m['fidelity']} | missing: {m['why']} | | | | |"
        )
    lines.append("")
    lines.append("Cheapest within the goals (1 % error; 0.5 mm on the hold):")
    lines.append("")
    for key, best in ladder["cheapest_within_goals"].items():
        if best["fidelity"] is None:
            lines.append(f"- {key.replace('free_bending', 'free bending')}: none ({best['why']})")
        else:
            cost = best.get("cost_s")
            speed = _fmt_cost(cost) if cost is not None else f"{best['speedup_vs_real_time']:.3g}x"
            lines.append(
                f"- {key.replace('free_bending', 'free bending')}: "
                f"{best['fidelity']}, {best['label']} ({speed})"
            )
    lines.append("")
    lines.append(
        "Every figure is measured, in these runs (the result files carry no timestamp; "
        "the commit that last wrote each stands for it):"
    )
    lines.append("")
    for name, prov in ladder["sources"].items():
        if prov.get("missing"):
            lines.append(f"- `{name}.json`: missing")
            continue
        dirty = ", working copy differs" if prov["working_copy_differs"] else ""
        lines.append(
            f"- `{name}.json`: measured on {prov['machine']}, committed "
            f"{(prov['commit_date_utc'] or '?')[:16].replace('T', ' ')} UTC "
            f"({prov['commit']}){dirty}"
        )
    return "\n".join(lines) + "\n"


def doc_table(text: str) -> str | None:
    """The generated block of docs/performance.md, or None if it has none."""
    start = text.find(TABLE_BEGIN)
    end = text.find(TABLE_END)
    if start < 0 or end < start:
        return None
    return text[start + len(TABLE_BEGIN) : end]


def update_doc(ladder: dict[str, Any], path: Path = DOC) -> None:
    text = path.read_text()
    old = doc_table(text)
    if old is None:
        raise ValueError(f"{path} has no {TABLE_BEGIN.strip()} ... {TABLE_END} block")
    path.write_text(text.replace(TABLE_BEGIN + old, TABLE_BEGIN + table_markdown(ladder), 1))


COLOURS = {
    "energy model": "tab:green",
    "quasi-static": "tab:purple",
    "dynamic adaptive": "tab:blue",
    "dynamic fixed": "tab:cyan",
    "dynamic fine": "tab:gray",
    "MuJoCo": "tab:orange",
    "FE": "tab:red",
}
MARKERS = {
    "energy model": "o",
    "quasi-static": "D",
    "dynamic adaptive": "s",
    "dynamic fixed": "v",
    "dynamic fine": "P",
    "MuJoCo": "^",
    "FE": "*",
}


#: Label offsets (points) where the default, up and to the right, would collide.
LABEL_OFFSETS = {
    ("free_bending", "MuJoCo", "sim"): (-9, -14),
    ("free_bending", "FE", "fe"): (-9, 4),
    ("hold", "MuJoCo", "quasi_static"): (-9, 4),
    ("hold", "dynamic fine", "sim"): (7, -14),
}


def _draw(ax: Any, p: dict[str, Any], x: float, floor: float, panel: str) -> None:
    err = p.get("error_pct")
    y = floor if err is None or err < floor else err
    colour = COLOURS.get(p["fidelity"], "k")
    kw: dict[str, Any] = {"marker": MARKERS.get(p["fidelity"], "o"), "ls": "none", "zorder": 3}
    if p.get("open_marker"):
        kw.update(mfc="white", mec=colour, mew=1.8)
    else:
        kw.update(color=colour)
    if not p["main"]:
        ax.plot(x, y, ms=4, alpha=0.35, **kw)
        return
    ax.plot(x, y, ms=11 if p["fidelity"] == "FE" else 8, **kw)
    text = p["fidelity"] + (" (reference)" if p.get("reference") else "")
    if p["fidelity"] == "FE":
        text = (
            "FE "
            + p["label"].split(",")[0]
            + (" (reference;\nown error unknown)" if p.get("reference") else "")
        )
    if p["fidelity"] == "energy model" and p.get("open_marker"):
        text = "model, " + p["label"]
    text += f" [{p['source']}.json]"
    offset = LABEL_OFFSETS.get((panel, p["fidelity"], p["source"]), (7, 4))
    ax.annotate(
        text,
        (x, y),
        textcoords="offset points",
        xytext=offset,
        ha="right" if offset[0] < 0 else "left",
        fontsize=8,
        color=colour,
    )


def _free_panel(ax: Any, ladder: dict[str, Any]) -> None:
    floor = FLOOR_PCT["free_bending"]
    model_cost = next(
        (
            p["cost_s"]
            for p in ladder["free_bending"]
            if p["fidelity"] == "energy model" and p["main"]
        ),
        None,
    )
    for p in ladder["free_bending"]:
        x = p.get("cost_s") if p.get("cost_s") is not None else model_cost
        if x is not None:
            _draw(ax, p, x, floor, "free_bending")
    rt = ladder["free_bending_sim_s_per_answer"]
    ax.axhline(GOAL_ERROR_PCT, color="k", ls="--", lw=1)
    ax.text(2e-8, GOAL_ERROR_PCT * 1.6, "1 % goal", fontsize=8)
    ax.axvline(rt / GOAL_SPEEDUP, color="k", ls=":", lw=1)
    ax.text(rt / GOAL_SPEEDUP * 1.2, 1e-11, f"100x real time\n({rt:g} sim s an answer)", fontsize=8)
    ax.set(
        xscale="log",
        yscale="log",
        xlabel="cost per answer: wall s for one settled tip angle (measured)",
        ylabel=f"tip-angle error, % (floor {floor:g})",
        title="free bending: filled vs FingerModel.angle, open vs FE " + FE_MESH_FINE,
        xlim=(3e-9, 3e3),
        ylim=(floor / 3, 300),
    )


def _hold_panel(ax: Any, ladder: dict[str, Any]) -> None:
    floor = FLOOR_PCT["hold"]
    for p in ladder["hold"]:
        if p.get("speedup_vs_real_time") is not None:
            _draw(ax, p, p["speedup_vs_real_time"], floor, "hold")
    mj = next((p for p in ladder["hold"] if p["fidelity"] == "MuJoCo"), None)
    ax.axhline(GOAL_ERROR_PCT, color="k", ls="--", lw=1)
    positions = [
        p["position_error_mm"] for p in ladder["hold"] if p.get("position_error_mm") is not None
    ]
    over = [
        f"{p['fidelity']} {p['position_error_mm']:.2g} mm"
        for p in ladder["hold"]
        if (p.get("position_error_mm") or 0.0) > GOAL_POSITION_MM
    ]
    within = not over
    ax.text(
        0.07,
        GOAL_ERROR_PCT * 0.8,
        f"1 % force goal; {GOAL_POSITION_MM} mm position goal: "
        + (
            f"every point within (worst {max(positions):.2g} mm)"
            if within
            else "over it: " + ", ".join(over)
        ),
        fontsize=8,
        va="top",
    )
    for x, what in ((GOAL_SPEEDUP, "100x goal"), (AIM_SPEEDUP, "1000x aim")):
        ax.axvline(x, color="k", ls=":", lw=1)
        ax.text(x * 1.1, 2e-2, what, fontsize=8, rotation=90)
    if mj is not None:
        x = GOAL_OVER_MUJOCO * mj["speedup_vs_real_time"]
        ax.axvline(x, color=COLOURS["MuJoCo"], ls=":", lw=1)
        ax.text(x * 1.1, 2e-2, "10x MuJoCo", fontsize=8, rotation=90, color=COLOURS["MuJoCo"])
    ax.set(
        xscale="log",
        yscale="log",
        xlabel="real-time factor, wall clock (measured; higher is faster)",
        ylabel=f"worst finger's normal-force error, % (floor {floor:g})",
        title=f"hold: {HOLD_SCENE} (30 mm, tip, to 10 N) vs the same file's dynamic fine run",
        xlim=(0.05, 3000),
        ylim=(floor / 3, 100),
    )


def figure(ladder: dict[str, Any]) -> Any:
    import matplotlib.pyplot as plt  # noqa: PLC0415 - only when drawing

    fig, (ax_f, ax_h) = plt.subplots(1, 2, figsize=(15, 6.5))
    _free_panel(ax_f, ladder)
    _hold_panel(ax_h, ladder)
    for ax in (ax_f, ax_h):
        ax.grid(True, which="major", alpha=0.3)
    missing = "; ".join(
        f"{m['fidelity']} ({m['panel'].replace('_', ' ')}): {m['why']}" for m in ladder["missing"]
    )
    runs = "; ".join(
        f"{n}.json {p.get('commit_date_utc', '?')[:16]} {p.get('machine', '')}"
        + (" (working copy differs)" if p.get("working_copy_differs") else "")
        for n, p in ladder["sources"].items()
        if not p.get("missing")
    )
    fig.text(
        0.01,
        0.075,
        "Faint (free bending): the model's other solvers (model.json), the sim's other fixed "
        "resolutions and MuJoCo's other steps (sim.json). Errors under a panel's floor, and "
        "references, are drawn at the floor. [file] names the result file of each point.",
        fontsize=7,
    )
    fig.text(0.01, 0.05, "Runs mixed: " + runs, fontsize=7, wrap=True)
    fig.text(0.01, 0.01, "Not in the results: " + missing, fontsize=7, wrap=True)
    fig.suptitle("The fidelity ladder: speed against accuracy, from the benchmarks' result files")
    fig.tight_layout(rect=(0, 0.1, 1, 0.97))
    return fig


def main(argv: list[str] | None = None) -> int:
    parser = argument_parser(__doc__)
    parser.add_argument(
        "--results", type=Path, default=RESULTS, help="where to read the result files"
    )
    parser.add_argument(
        "--committed",
        action="store_true",
        help="read the result files as HEAD has them, not the working copy",
    )
    parser.add_argument(
        "--table", action="store_true", help="print the table made from ladder.json"
    )
    parser.add_argument(
        "--update-doc", action="store_true", help="rewrite docs/performance.md's table"
    )
    args = parse_args(parser, argv)
    if args.table or args.update_doc:
        ladder = json.loads((args.out / "ladder.json").read_text())
        if args.update_doc:
            update_doc(ladder)
        sys.stdout.write(table_markdown(ladder))
        return 0
    from vel_gripper_model import FingerModel  # noqa: PLC0415 - the model's 130 kPa angle

    docs, prov = load_sources(args.results, committed=args.committed)
    ladder = build(docs, float(FingerModel().angle(130e3)), sim_seconds_per_answer())
    report = {
        "what": __doc__.strip().split("\n\n")[0],
        "hold_scene": HOLD_SCENE,
        "hold_scene_why": "the only contact scene with a figure under quasi-static, dynamic "
        "and MuJoCo (quasi_static.json has no quasi-static figure for the bottle and the "
        "other held objects; its two cylinder holds have no MuJoCo run)",
        "axes": {
            "free_bending": "cost per answer (wall s, log) against tip-angle error (%, log)",
            "hold": "real-time factor (wall, log) against normal-force error (%, log)",
        },
        "goals": {
            "error_pct": GOAL_ERROR_PCT,
            "position_mm": GOAL_POSITION_MM,
            "speedup": GOAL_SPEEDUP,
            "aim_speedup": AIM_SPEEDUP,
            "over_mujoco": GOAL_OVER_MUJOCO,
            "pull_out_ms": GOAL_PULL_OUT_MS,
            "pull_out_error_pct": GOAL_PULL_OUT_ERROR_PCT,
        },
        "free_bending_sim_s_per_answer": sim_seconds_per_answer(),
        "sources": prov,
        **ladder,
    }
    write_results("ladder", report, figure({**report}), args.out, quick=args.quick)
    return 0


if __name__ == "__main__":
    sys.exit(main())
