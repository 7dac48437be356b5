"""Build a sweep folder: presolve every point with vehdyn, write the cases (optionally in a process pool).

A case appears under ``cases/`` only complete (written in ``.staging/`` and renamed into place);
``sweep.csv``, ``sweep.json`` and the cluster files are rewritten only when their text changes.
"""

from __future__ import annotations

import csv
import json
import logging
import math
import os
import shutil
import time
from collections.abc import Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np

from vehdyn import __version__ as csm_version
from vehdyn import interrupt
from vehdyn.constants import GRAVITY_M_S2
from vehdyn.errors import ConfigError, DataError, GeometryError, GroundIntersectionError
from vehdyn.fsutil import (
    MARKER,
    clean_stale_in,
    csv_text,
    exclusive_lock,
    is_csm_output,
    json_default,
    json_text,
    read_marker,
    rmtree,
    write_if_changed,
    write_marker,
)
from vehdyn.steady import solve_batch

from ..case import prepare_case, write_case
from ..config import CaseConfig
from ..slurm import write_cluster_files
from .spec import SweepPoint, SweepSpec, quantize
from .store import POINT_FILE, STORE_DIR, SUPERSEDED_DIR, case_results, gc_store, link_into_store, replace_dir

log = logging.getLogger(__name__)

CASES_DIR = "cases"
STAGING_DIR = ".staging"
SWEEP_CSV = "sweep.csv"
SKIPS_FILE = ".csm_skipped.json"  #: skipped points by input hash: a re-run does not re-solve them

ReasonCode = Literal["lateral_g_cap", "tyre_saturation", "ground_intersection", "geometry", "invalid"]

#: sweep.csv columns (fixed, in this order)
CSV_COLUMNS = (
    "name", "kind", "straight_pose", "status", "reason_code", "reason", "case_dir", "straight_case",
    "radius_m", "speed_m_s", "lateral_accel_g", "ride_height_front_m", "ride_height_rear_m",
    "extra_yaw_deg", "extra_roll_deg", "extra_steer_deg", "fan_speed_fraction", "direction", "load_model",
    "op_speed_m_s", "op_radius_m", "op_lateral_accel_g", "op_yaw_rate_rad_s", "op_sideslip_rad", "op_roll_rad",
    "op_steer_inner_rad", "op_steer_outer_rad", "op_slip_front_rad", "op_slip_rear_rad",
    "op_saturated_front", "op_saturated_rear", "disk_bytes", "shared_bytes", "input_hash",
)



@dataclass(frozen=True, slots=True, kw_only=True)
class BuildReport:
    """What one ``csm sweep`` build did (byte counts are apparent file sizes)."""

    out_dir: Path
    rows: tuple[dict[str, Any], ...]
    built: tuple[str, ...]  #: cases written by this build
    unchanged: tuple[str, ...]  #: cases already up to date
    skipped: tuple[str, ...]
    stale: tuple[str, ...]  #: case folders no longer in the spec (kept unless prune)
    kept_results: tuple[str, ...] = ()  #: folders under superseded/ where rebuilt cases' results were kept
    pruned: tuple[str, ...] = ()  #: stale cases deleted by prune
    seconds: float
    cases_bytes: int  #: sum over cases of the bytes each holds alone
    store_bytes: int  #: shared geometry, counted once
    apparent_bytes: int  #: what the cases would hold without sharing

    @property
    def total_bytes(self) -> int:
        return self.cases_bytes + self.store_bytes

    @property
    def n_cases(self) -> int:
        return len(self.built) + len(self.unchanged)


@dataclass(frozen=True, slots=True, kw_only=True)
class _Task:
    name: str
    kind: Literal["corner", "straight"]
    case: dict[str, Any]
    base_dir: str
    extra_rad: tuple[float, float, float]
    out_dir: str
    previews: bool
    input_hash: str
    row: dict[str, Any]
    discard_results: bool = False


def _input_row(pt: SweepPoint, direction: str, load_model: str) -> dict[str, Any]:
    level = pt.straight and not pt.posed  # a posed reference records the turn it is posed as
    return {"name": pt.name, "kind": "straight" if pt.straight else "corner",
            "straight_pose": ("turn" if pt.posed else "level") if pt.straight else None,
            "radius_m": None if level else pt.radius_m, "speed_m_s": pt.speed_m_s,
            "lateral_accel_g": pt.lateral_accel_g, "ride_height_front_m": pt.ride_height_front_m,
            "ride_height_rear_m": pt.ride_height_rear_m,
            "extra_yaw_deg": quantize("extra_yaw_deg", math.degrees(pt.extra_yaw_rad)),
            "extra_roll_deg": quantize("extra_roll_deg", math.degrees(pt.extra_roll_rad)),
            "extra_steer_deg": quantize("extra_steer_deg", math.degrees(pt.extra_steer_rad)),
            "fan_speed_fraction": pt.fan_speed_fraction,  # blank: the base case's fans
            "direction": None if level else direction, "load_model": None if level else load_model}


def _op_row(d: Mapping[str, Any], i: int | None = None) -> dict[str, Any]:
    """Derived operating point columns from a solve_batch dict (index i) or a SteadyState (i None)."""
    def g(k: str) -> Any:
        v = d[k]
        return v[i] if i is not None else v

    return {"op_speed_m_s": float(g("speed_m_s")), "op_radius_m": float(g("radius_m")),
            "op_lateral_accel_g": float(g("lateral_accel_g")), "op_yaw_rate_rad_s": float(g("yaw_rate_rad_s")),
            "op_sideslip_rad": float(g("sideslip_rad")), "op_roll_rad": float(g("roll_rad")),
            "op_steer_inner_rad": float(g("steer_inner_rad")), "op_steer_outer_rad": float(g("steer_outer_rad")),
            "op_slip_front_rad": float(g("slip_front_rad")), "op_slip_rear_rad": float(g("slip_rear_rad")),
            "op_saturated_front": bool(g("saturated_front")), "op_saturated_rear": bool(g("saturated_rear"))}


def _skip(row: dict[str, Any], code: ReasonCode, reason: str) -> dict[str, Any]:
    return dict(row, status="skipped", reason_code=code, reason=reason)


def _presolve(spec: SweepSpec, pts: Sequence[SweepPoint], rows: dict[str, dict[str, Any]]) -> list[SweepPoint]:
    """Vectorised vehdyn solve of the cornering points: skip those above the cap or saturated."""
    if not pts:
        return []
    cfg = CaseConfig.from_mapping(spec.point_case(pts[0]), spec.base_dir)
    veh = cfg.vehicle
    cap = veh.lateral_accel_cap_g
    r = np.array([p.radius_m for p in pts])
    v = np.array([p.speed_m_s if p.speed_m_s is not None else math.sqrt(float(p.lateral_accel_g or 0.0) * GRAVITY_M_S2
                  * p.radius_m) for p in pts])
    d: dict[str, Any] = {}
    dirs = np.array([spec.point_direction(p) for p in pts])
    for dr in dict.fromkeys(dirs.tolist()):  # one vectorised solve per turn direction, merged by point
        sel = dirs == dr
        part = solve_batch(veh, r[sel], v[sel], dr, spec.load_model)
        for k, arr in part.items():
            a = np.asarray(arr)
            if a.ndim == 0 or a.shape[-1] != int(sel.sum()):
                d.setdefault(k, a)
                continue
            full = d.setdefault(k, np.zeros(a.shape[:-1] + (len(pts),), dtype=a.dtype))
            full[..., sel] = a
    keep = []
    for i, p in enumerate(pts):
        row = rows[p.name]
        row.update(_op_row(d, i))
        ay_g = float(v[i] ** 2 / r[i] / GRAVITY_M_S2)
        if (p.lateral_accel_g is not None and p.lateral_accel_g > cap) or ay_g > cap:
            rows[p.name] = _skip(row, "lateral_g_cap",
                                 f"{ay_g:.4f} G at {v[i]:.3f} m/s, R = {r[i]:g} m exceeds the lateral-acceleration cap "
                                 f"{cap:g} G (vehicle.lateral_accel_cap_g)")
            continue
        sat = [n for n in ("front", "rear") if bool(d[f"saturated_{n}"][i])]
        if sat:
            why = "; ".join(f"{n} axle demand {float(d[f'axle_force_{n}_n'][i]):.0f} N > capacity "
                            f"{float(d[f'capacity_{n}_n'][i]):.0f} N" for n in sat)
            rows[p.name] = _skip(row, "tyre_saturation", f"tyres saturate at {ay_g:.4f} G, {v[i]:.3f} m/s, "
                                 f"R = {r[i]:g} m: {why}")
            continue
        keep.append(p)
    return keep


def _build_case(t: _Task) -> dict[str, Any]:
    """Prepare and write one case (runs in a worker process when jobs > 1)."""
    out = Path(t.out_dir)
    row = dict(t.row)
    cfg = CaseConfig.from_mapping(t.case, Path(t.base_dir))
    try:
        ctx = prepare_case(cfg, extra_yaw_rad=t.extra_rad[0], extra_roll_rad=t.extra_rad[1], extra_steer_rad=t.extra_rad[2])
    except GeometryError as exc:
        code: ReasonCode = "ground_intersection" if isinstance(exc, GroundIntersectionError) else "geometry"
        return _skip(row, code, str(exc))
    except ConfigError as exc:  # vehdyn refused the operating point (e.g. the lateral-g cap)
        return _skip(row, "lateral_g_cap" if "cap" in str(exc) else "invalid", str(exc))
    if ctx.steady is not None:
        row.update(_op_row(ctx.steady.data, 0))
        sd = ctx.steady.to_dict()
        if sd["saturated_front"] or sd["saturated_rear"]:
            return _skip(row, "tyre_saturation", "; ".join(ctx.steady.warnings))
    else:
        if ctx.posed_state is not None:  # posed as its turn: the turn's state is the pose's
            row.update(_op_row(ctx.posed_state.data, 0))
        row["op_speed_m_s"] = ctx.speed_m_s
    staging = out / STAGING_DIR / t.name
    if staging.exists():  # .staging is the sweep's own scratch folder: only csm writes there
        shutil.rmtree(staging)
    write_case(ctx, staging, previews=t.previews)
    own, shared = link_into_store(staging, out / STORE_DIR)
    # the marker lists the point file too; its size does not depend on the point file's text (fixed-length
    # digests), so the case's own bytes can hold it before the point file is written
    s_old = (staging / MARKER).stat().st_size if (staging / MARKER).is_file() else 0
    (staging / POINT_FILE).write_text("", encoding="utf-8")
    own += write_marker(staging, "case folder").stat().st_size - s_old
    row.update(status="built", reason_code=None, reason=None, case_dir=f"{CASES_DIR}/{t.name}", disk_bytes=own,
               shared_bytes=shared, input_hash=t.input_hash)
    point_size = 0
    for _ in range(4):  # the point file counts to the case's own bytes, and holds that count
        text = json_text({"csm_version": csm_version, "name": t.name, "input_hash": t.input_hash, "row": row})
        if len(text.encode()) == point_size:
            break
        point_size = len(text.encode())
        row["disk_bytes"] = own + point_size
    (staging / POINT_FILE).write_text(text, encoding="utf-8")
    write_marker(staging, "case folder")  # the point file and the store's hard links count as csm's own
    kept = replace_dir(staging, out / CASES_DIR / t.name, aside_dir=out / SUPERSEDED_DIR,
                       discard_results=t.discard_results)
    if kept is not None:
        row = dict(row, kept_results=str(kept.relative_to(out)))
    return row


SWEEP_KIND = "sweep folder"
#: what csm writes at the top of a sweep folder (a folder of an older csm without the marker holds only these)
_SWEEP_ENTRIES = frozenset({CASES_DIR, STORE_DIR, STAGING_DIR, SUPERSEDED_DIR, SWEEP_CSV, "sweep.json", SKIPS_FILE,
                            ".csm_sweep.lock", "submit_slurm.sh", "starccm_batch.txt", "submit_starccm_slurm.sh",
                            "run.csv", "converged.csv", "aeromap.csv", "plots", MARKER})


def claim_sweep_dir(out: Path) -> None:
    """Make *out* a sweep folder, or check it is one: csm builds only in a folder it made (or an empty one).

    Raises
    ------
    ConfigError
        *out* is a regular file, or a non-empty folder csm did not make as a sweep folder (a case
        folder, a user's folder): nothing in it is touched, whatever the flags.
    """
    if os.path.lexists(out) and not out.is_dir():
        raise ConfigError(f"{out}: is a regular file, not a sweep folder")
    if is_csm_output(out, SWEEP_KIND):
        return
    if out.is_dir():
        m = read_marker(out)
        if m is not None:
            raise ConfigError(f"{out}: is a csm {m['csm_output']}, not a sweep folder; give another -o")
        entries = {p.name for p in out.iterdir()}
        legacy = False
        if entries and entries <= _SWEEP_ENTRIES:  # built by csm before folders carried the marker
            try:
                legacy = "csm_version" in json.loads((out / "sweep.json").read_text(encoding="utf-8"))
            except (OSError, ValueError, TypeError):
                legacy = False
        if entries and not legacy:
            raise ConfigError(f"{out}: not a sweep folder csm made and not empty ({', '.join(sorted(entries)[:3])}"
                              f"{' ...' if len(entries) > 3 else ''}); csm builds a sweep only in a new or empty "
                              "folder, or one it built before")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ConfigError(f"{out}: cannot make the sweep folder ({exc.strerror or exc})") from None
    write_marker(out, SWEEP_KIND, record_files=False)


def _clean_leftovers(out: Path) -> None:
    """Remove what a killed build left: the staging folder and csm's temporary folders beside cases.

    A case a killed rebuild had moved aside is put back. Nothing else in cases/ is touched, hidden or not.
    """
    st = out / STAGING_DIR
    if st.is_dir() and not st.is_symlink():
        rmtree(st)
    if (out / CASES_DIR).is_dir():
        clean_stale_in(out / CASES_DIR)


def _existing(case_dir: Path) -> dict[str, Any] | None:
    pf = case_dir / POINT_FILE
    if not pf.is_file():
        return None
    try:
        d = json.loads(pf.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return d if isinstance(d, dict) else None


def _read_skips(out: Path) -> dict[str, Any]:
    try:
        d = json.loads((out / SKIPS_FILE).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}
    return d if isinstance(d, dict) else {}


def build_sweep(spec: SweepSpec, out_dir: str | Path, *, jobs: int = 1, force: bool = False, prune: bool = False,
                discard_results: bool = False, progress: bool | None = False) -> BuildReport:
    """Build (or bring up to date) every case of *spec* under *out_dir*.

    Parameters
    ----------
    spec : SweepSpec
        The validated sweep.
    out_dir : path
        Sweep folder (created).
    jobs : int
        Worker processes for writing cases (1: in this process).
    force : bool
        Rebuild every point even when its inputs did not change.
    prune : bool
        Delete case folders that are no longer points of the spec (they are kept by default), but
        only cases csm wrote that hold no other file (solver results, logs) unless *discard_results*.
    discard_results : bool
        A rebuilt (changed, or *force*) case holding solver results is deleted, and --prune deletes
        stale cases holding results. Without it such a case is kept: a rebuilt one under
        ``superseded/NAME.K``, a stale one where it is.
    progress : bool or None
        tqdm progress bar on stderr (None: only on a terminal).
    """
    from tqdm import tqdm

    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise ConfigError(f"jobs = {jobs!r}: must be an integer >= 1")
    t0 = time.perf_counter()
    out = Path(out_dir).resolve()
    claim_sweep_dir(out)
    with exclusive_lock(out / ".csm_sweep.lock", "another csm sweep is building this folder"):
        interrupt.check()
        _clean_leftovers(out)
        rows: dict[str, dict[str, Any]] = {}
        old_skips = _read_skips(out)
        built: list[str] = []
        unchanged: list[str] = []
        kept: list[str] = []
        bar = tqdm(total=0, desc="csm sweep", unit="case", disable=None if progress is None else not progress, leave=False)
        pool: ProcessPoolExecutor | None = None
        try:
            def phase(points: Sequence[SweepPoint], presolve: bool) -> None:
                todo: list[SweepPoint] = []
                hashes = {}
                for p in points:
                    h = spec.point_hash(p)
                    hashes[p.name] = h
                    ex = None if force else _existing(out / CASES_DIR / p.name)
                    sk = None if force else old_skips.get(p.name)
                    if ex is not None and ex.get("input_hash") == h and isinstance(ex.get("row"), dict):
                        rows[p.name] = ex["row"]
                        unchanged.append(p.name)
                    elif isinstance(sk, dict) and sk.get("input_hash") == h:
                        rows[p.name] = sk  # skipped before with the same inputs: same reason
                    else:
                        rows[p.name] = dict(_input_row(p, spec.point_direction(p), spec.load_model), input_hash=h)
                        todo.append(p)
                if presolve:
                    todo = _presolve(spec, todo, rows)
                if not todo:
                    return
                old = [p.name for p in todo if os.path.lexists(out / CASES_DIR / p.name)]
                foreign = [n for n in old if case_results(out / CASES_DIR / n) is None]
                if foreign:  # refused before anything is built: nothing half done
                    raise ConfigError(f"{out / CASES_DIR}: {len(foreign)} folder(s) named like points of this "
                                      f"sweep were not written by csm ({', '.join(foreign[:3])}"
                                      f"{' ...' if len(foreign) > 3 else ''}); move them away")
                if old:
                    log.info("rebuilding %d case(s) whose inputs changed", len(old))
                bar.total += len(todo)
                bar.refresh()
                tasks = [_Task(name=p.name, kind="straight" if p.straight else "corner", case=spec.point_case(p),
                               base_dir=str(spec.base_dir), extra_rad=(p.extra_yaw_rad, p.extra_roll_rad, p.extra_steer_rad),
                               out_dir=str(out), previews=spec.previews, input_hash=hashes[p.name], row=rows[p.name],
                               discard_results=discard_results)
                         for p in todo]
                nonlocal pool
                if jobs > 1 and len(tasks) > 2 * jobs and pool is None:
                    pool = ProcessPoolExecutor(max_workers=jobs, mp_context=_mp_context())
                results = (pool.map(_build_case, tasks) if pool is not None else map(_build_case, tasks))
                for t, res in zip(tasks, results, strict=True):
                    interrupt.check()  # a Ctrl-C a library swallowed stops the build at the next case
                    if res.get("kept_results"):
                        kept.append(res.pop("kept_results"))
                    rows[t.name] = res
                    if res["status"] == "built":
                        built.append(t.name)
                    bar.update(1)

            corner = list(spec.points)
            phase(corner, presolve=True)
            straight: list[SweepPoint] = []
            if spec.straight_reference:
                # keyed by name: a level reference's name is its (speed, ride heights, fan speed where swept), shared
                # by the corners at those values; a posed one's is its corner's
                seen: dict[str, SweepPoint] = {}
                for p in corner:
                    r = rows[p.name]
                    if r.get("status") != "built":
                        continue
                    speed = float(r["op_speed_m_s"])
                    sp = (spec.posed_straight_point(p, speed) if spec.straight_pose == "turn" else
                          spec.straight_point(speed, p.ride_height_front_m, p.ride_height_rear_m, p.fan_speed_fraction))
                    seen.setdefault(sp.name, sp)
                    r["straight_case"] = sp.name
                straight = list(seen.values())
                phase(straight, presolve=False)
                for p in corner:  # a straight reference that could not be built is no reference
                    sc = rows[p.name].get("straight_case")
                    if sc and rows[sc].get("status") != "built":
                        rows[p.name]["straight_case"] = None
        finally:
            bar.close()
            if pool is not None:
                pool.shutdown(wait=True, cancel_futures=True)
        if (out / STAGING_DIR).is_dir():
            shutil.rmtree(out / STAGING_DIR)
        order = [p.name for p in corner] + [p.name for p in straight]
        all_rows = tuple(rows[n] for n in order)
        live = {r["name"] for r in all_rows if r.get("status") == "built"}
        stale = tuple(sorted(p.name for p in (out / CASES_DIR).iterdir() if p.is_dir() and not p.name.startswith(".")
                             and p.name not in live)) if (out / CASES_DIR).is_dir() else ()
        pruned = _prune(out / CASES_DIR, stale, discard_results) if prune else ()
        left = [n for n in stale if n not in pruned]
        if left and not prune:
            log.warning("%d case folder(s) under %s are no longer points of this spec and were left alone "
                        "(--prune deletes those csm wrote): %s", len(left), out / CASES_DIR, ", ".join(left[:5])
                        + (" ..." if len(left) > 5 else ""))
        write_if_changed(out / SWEEP_CSV, csv_text(all_rows, CSV_COLUMNS))
        skips = {r["name"]: r for r in all_rows if r.get("status") == "skipped"}
        write_if_changed(out / SKIPS_FILE, json.dumps(skips, indent=1, sort_keys=True, default=json_default) + "\n")
        done = [r for r in all_rows if r.get("status") == "built"]
        write_cluster_files(out, spec.name, spec.solvers, spec.slurm, [str(r["case_dir"]) for r in done])
        store_bytes = gc_store(out / STORE_DIR)
        cases_bytes = sum(int(r.get("disk_bytes") or 0) for r in done)
        apparent = sum(int(r.get("disk_bytes") or 0) + int(r.get("shared_bytes") or 0) for r in done)
        summary = {"name": spec.name, "csm_version": csm_version, "source": str(spec.source) if spec.source else None,
                   "mode": spec.mode, "varied": list(spec.varied), "solvers": list(spec.solvers),
                   "points": len(spec.points), "cases": len(done),
                   "skipped": sum(r.get("status") == "skipped" for r in all_rows)}
        write_if_changed(out / "sweep.json", json.dumps(summary, indent=2, sort_keys=True) + "\n")
    return BuildReport(out_dir=out, rows=all_rows, built=tuple(built), unchanged=tuple(unchanged),
                       skipped=tuple(r["name"] for r in all_rows if r.get("status") == "skipped"), stale=stale,
                       kept_results=tuple(kept), pruned=pruned,
                       seconds=time.perf_counter() - t0, cases_bytes=cases_bytes, store_bytes=store_bytes,
                       apparent_bytes=apparent)


def _prune(cases: Path, stale: Sequence[str], discard_results: bool) -> tuple[str, ...]:
    """Delete the stale cases csm wrote and that hold nothing else (or anything, with *discard_results*)."""
    done = []
    for n in stale:
        res = case_results(cases / n)
        if res is None:
            log.warning("--prune: %s was not written by csm: left alone", cases / n)
        elif res and not discard_results:
            log.warning("--prune: case %s holds %d file(s) csm did not write (%s%s): kept (--discard-results "
                        "deletes it)", n, len(res), ", ".join(res[:3]), " ..." if len(res) > 3 else "")
        else:
            rmtree(cases / n)
            done.append(n)
    if done:
        log.info("pruned %d case(s) no longer in the spec", len(done))
    return tuple(done)


def _mp_context() -> Any:
    import multiprocessing

    # spawn: workers start clean (no inherited threads or locks, e.g. tqdm's monitor)
    return multiprocessing.get_context("spawn")


def read_sweep_csv(out_dir: str | Path) -> list[dict[str, str]]:
    """Rows of ``DIR/sweep.csv`` as written by :func:`build_sweep` (text values)."""
    p = Path(out_dir) / SWEEP_CSV
    if not p.is_file():
        raise DataError(f"{p}: no sweep.csv (build the sweep first: csm sweep SPEC.yaml -o {out_dir})")
    try:
        with p.open(newline="", encoding="utf-8") as fh:
            rows = list(csv.DictReader(fh))
            header = set(rows[0]) if rows else set()
    except UnicodeDecodeError:
        raise DataError(f"{p}: not UTF-8 text (not a sweep.csv csm wrote); rebuild it with csm sweep") from None
    except (OSError, csv.Error) as exc:
        raise DataError(f"{p}: unreadable ({exc}); rebuild it with csm sweep") from None
    missing = [c for c in ("name", "status", "case_dir") if rows and c not in header]
    if missing or any(None in r for r in rows):
        raise DataError(f"{p}: not a sweep.csv csm wrote (missing column(s) {', '.join(missing) or 'none'}, or rows "
                        "longer than the header); rebuild it with csm sweep")
    return rows
