"""The validation study of issue 7: cornering cases against their straight-line twins, SRF vs MRF.

``python -m cfdsetup.validation -o runs/validation --preset coarse [--preset medium]`` writes each
case (from ``cases/validation/*.yaml``), runs it with OpenFOAM (skipping cases already done), and
writes ``summary.csv``, ``validation.md`` (tables) and convergence plots (coefficient histories and
residuals). Re-running continues where it stopped.
"""

from __future__ import annotations

import argparse
import csv
import json
import logging
import math
import threading
import time
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from vehdyn.config import load_yaml
from vehdyn.errors import ConfigError
from vehdyn.resources import cases_dir

from .case import prepare_case, write_case
from .config import CaseConfig
from .results import coefficients, read_forces, summarize
from .run import run_case, solver_results

log = logging.getLogger(__name__)

#: (label, case file, straight?, mesh overrides, top-level overrides); pairs compared below. The *_shift cases
#: are their base case with the background grid moved by half a cell along and across the path (same cell
#: size): the difference measures mesh-placement noise. The *_posed cases are the straight case posed as
#: the turn (its roll, steer and sideslip, no rotating frame): against them the turn differs by the frame alone.
SHIFT = {"grid_offset_cells": 0.5}
POSED = {"straight_pose": "turn"}
CASES: tuple[tuple[str, str, bool, dict[str, Any], dict[str, Any]], ...] = (
    ("r250", "r250.yaml", False, {}, {}),
    ("r250_shift", "r250.yaml", False, SHIFT, {}),
    ("straight20", "r250.yaml", True, {}, {}),
    ("straight20_shift", "r250.yaml", True, SHIFT, {}),
    ("straight20_posed", "r250.yaml", True, {}, POSED),
    ("straight20_posed_shift", "r250.yaml", True, SHIFT, POSED),
    ("skidpad_srf", "skidpad_srf.yaml", False, {}, {}),
    ("skidpad_srf_shift", "skidpad_srf.yaml", False, SHIFT, {}),
    ("straight11", "skidpad_srf.yaml", True, {}, {}),
    ("skidpad_mrf", "skidpad_mrf.yaml", False, {}, {}),
)
#: (case, reference, text, the case whose shifted twin gives the mesh-placement noise of this comparison,
#: placement means: each side the mean of its case and its shifted twin when both twins are there, see compare)
PAIRS = (("r250", "straight20", "R = 250 m vs straight, 20 m/s", "straight20", True),
         ("r250", "straight20_posed", "R = 250 m vs straight posed as the turn, 20 m/s", "straight20_posed", True),
         ("skidpad_srf", "straight11", "skidpad R = 8.125 m vs straight, 11 m/s", "skidpad_srf", False),
         ("skidpad_mrf", "skidpad_srf", "skidpad MRF vs SRF", "skidpad_srf", False))
KEYS = ("cla_m2", "cda_m2", "side_area_m2", "balance_front", "yaw_moment_nm")
BAND_KEYS = ("cla_m2", "cda_m2", "side_area_m2", "balance_front")
MESH_LEVELS = ("coarse", "medium", "default", "fine")  #: coarse to fine
#: apparent orders a GCI is reported for: a quarter to twice the formal order (2) of csm's schemes
P_RANGE = (0.5, 4.0)


def pct(a: float, b: float) -> float:
    """(a - b)/|b| in %."""
    return 100.0 * (a - b) / abs(b) if b else math.nan


def build_and_run(out: Path, preset: str, labels: Sequence[str] | None = None, n_procs: int = 1,
                  iterations: int | None = None, jobs: int = 1) -> dict[str, dict[str, Any]]:
    """Write and run the validation cases of one mesh preset (skipping those already done); their summaries.

    *jobs* cases run at the same time (each on *n_procs* MPI ranks); a serial OpenFOAM run gives the same
    numbers whatever runs beside it, so ``jobs=2, n_procs=1`` on a 2-core machine halves the wall-clock
    time of the study and changes no result. Ctrl-C ends every running case (marked ``interrupted``).

    A case already done is read, not rerun. An interrupted or timed-out case with a written iteration is
    carried on from it (``Allrun NP continue``, to *iterations* when given); any other case holding solver
    results (a failed run, or one stopped before its first write) is refused with a ConfigError that names
    it: csm does not delete a solution. A case without results is written afresh.
    """
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise ConfigError(f"--jobs = {jobs!r}: must be an integer >= 1")
    src = cases_dir() / "validation"
    todo: list[tuple[str, Path, bool]] = []  # (label, case, carry the run on)
    cases: dict[str, Path] = {}
    for label, fname, straight, mesh_over, top_over in CASES:
        if labels and label not in labels:
            continue
        raw = load_yaml(src / fname)
        raw.update(top_over)
        raw["name"] = label
        raw["straight"] = straight
        raw["mesh"] = dict(raw.get("mesh") or {}, preset=preset, **mesh_over)
        if iterations:
            raw["openfoam"] = dict(raw.get("openfoam") or {}, iterations=iterations)
        case = out / preset / label
        cases[label] = case
        foam = case / "openfoam"
        status = foam / "csm_status.json"
        st = json.loads(status.read_text())["status"] if status.is_file() else None
        if st == "done":
            continue
        results = solver_results(foam) if foam.is_dir() else []
        if st in ("interrupted", "timeout") and any(r != "postProcessing" for r in results):
            todo.append((label, case, True))
        elif results:
            raise ConfigError(f"{case}: the {st or 'unfinished'} run's solver results are there ({', '.join(results[:3])}"
                              f"{', ...' if len(results) > 3 else ''}); csm does not delete them: move the folder "
                              "away to run the case afresh")
        else:
            cfg = CaseConfig.from_mapping(raw, src, source=src / fname)
            write_case(prepare_case(cfg), case, force=True, previews=False)
            todo.append((label, case, False))
    cancel = threading.Event()

    def run(item: tuple[str, Path, bool]) -> None:
        label, case, resume = item
        t0 = time.monotonic()
        r = run_case(case / "openfoam", n_procs=n_procs, cancel=cancel, resume=resume,
                     end_iteration=iterations if resume else None)
        log.warning("%s/%s: %s in %.0f s", preset, label, r["status"], time.monotonic() - t0)

    if jobs == 1 or len(todo) < 2:
        for item in todo:
            run(item)
    else:
        with ThreadPoolExecutor(max_workers=jobs) as pool:
            futures = [pool.submit(run, item) for item in todo]
            try:
                for f in futures:
                    f.result()
            except BaseException:
                cancel.set()  # end the other running cases too, then re-raise
                raise
    return _results(cases)


def _results(cases: dict[str, Path]) -> dict[str, dict[str, Any]]:
    res: dict[str, dict[str, Any]] = {}
    for label, case in cases.items():
        st = json.loads((case / "openfoam" / "csm_status.json").read_text())
        sm = summarize(case / "openfoam") if st["status"] == "done" else {}
        res[label] = {"status": st["status"], "seconds": st["seconds"], "cells": _cells(case / "openfoam"), **sm}
    return res


def existing_results(out: Path, preset: str, labels: Sequence[str] | None = None) -> dict[str, dict[str, Any]]:
    """The summaries of the validation cases of *preset* already run under *out* (nothing is written or run).

    Cases are taken in :data:`CASES` order; one without a ``csm_status.json`` (never run) is left out, so a
    study run in parts (coarse in CI, medium and default by hand, with their own iteration counts) is
    reported together: ``python -m cfdsetup.validation -o OUT --report-only``.
    """
    cases = {label: out / preset / label for label, *_ in CASES if (not labels or label in labels)
             and (out / preset / label / "openfoam" / "csm_status.json").is_file()}
    return _results(cases)


def compare(res: dict[str, dict[str, Any]], a: str, b: str, noise_case: str | None, *,
            placement_means: bool = False) -> dict[str, Any]:
    """Difference of case *a* against *b* per coefficient, with its noise band.

    For each coefficient k: delta = a_k - b_k (and in % of |b_k|); band = sqrt(m^2 + u_a^2 + u_b^2),
    m the mesh-placement noise (|c - c_shift| of *noise_case* and its half-cell-shifted twin: one sample
    of the difference two placements make, i.e. of the noise in a difference of two cases), u_a, u_b
    the iteration uncertainties of the two tail means (:func:`cfdsetup.results.verdict`). A twin that diverged
    or has no finite coefficients counts as missing (:func:`usable`). Without the
    shifted twin the band holds the iteration part only and ``mesh_noise`` is nan. ``resolved``: |delta|
    exceeds the band.

    *placement_means*, when ``a_shift`` and ``b_shift`` are both in *res* (with results): each side is the mean of its case
    and its shifted twin (two grid placements), delta = mean_a - mean_b, and the band is that of a
    difference of two such means: m = ½ hypot(a - a_shift, b - b_shift) (each pair's difference is one
    sample of sqrt(2) σ of its own case's placement noise; a mean of two placements has σ²/2), the
    iteration part ½ sqrt(Σ u²) over the four tail means. Meshes that differ more than by a shift (a
    sector against a box, a car posed otherwise) have their own placement noise, which one twin of the
    reference alone does not see (docs/validation.md, session 17). Without both twins it is the single
    comparison above; ``placement_means`` in the result says which was made.
    """
    means = placement_means and all(usable(res.get(f"{x}_shift")) for x in (a, b))
    out: dict[str, Any] = {"case": a, "reference": b, "placement_means": means}
    if means:
        ra2, rb2 = res[f"{a}_shift"], res[f"{b}_shift"]
        for k in BAND_KEYS:
            xa, xa2, xb, xb2 = (float(r[k]) for r in (res[a], ra2, res[b], rb2))
            ma, mb = 0.5 * (xa + xa2), 0.5 * (xb + xb2)
            m = 0.5 * math.hypot(xa - xa2, xb - xb2)
            u = 0.5 * math.sqrt(sum(float(r.get(f"{k}_unc", math.nan)) ** 2 for r in (res[a], ra2, res[b], rb2)))
            out[k] = _band_entry(ma - mb, abs(mb), m, u)
        return out
    ra, rb = res[a], res[b]
    shift = res.get(f"{noise_case}_shift") if noise_case else None
    base = res.get(noise_case) if noise_case else None
    pair = usable(shift) and usable(base)
    for k in BAND_KEYS:
        d = float(ra[k]) - float(rb[k])
        m = abs(float(shift[k]) - float(base[k])) if pair and shift and base else math.nan
        u = math.hypot(float(ra.get(f"{k}_unc", math.nan)), float(rb.get(f"{k}_unc", math.nan)))
        out[k] = _band_entry(d, abs(float(rb[k])), m, u)
    return out


def usable(r: dict[str, Any] | None) -> bool:
    """A case summary with every band coefficient finite and a solve that did not diverge (a diverged twin's
    numbers are no placement noise: one at 1e5 m² made a 2e5 % band, session 18)."""
    if not r or r.get("diverged"):
        return False
    return all(r.get(k) is not None and math.isfinite(float(r[k])) for k in BAND_KEYS)


def _band_entry(d: float, ref: float, m: float, u: float) -> dict[str, Any]:
    """One coefficient's difference *d* against |reference| *ref*, placement noise *m* (nan: unknown) and iteration
    uncertainty *u*: the band is their root sum of squares (u alone without m)."""
    band = math.hypot(m, u) if math.isfinite(m) else u
    return {"delta": d, "delta_pct": 100.0 * d / ref if ref else math.nan, "mesh_noise": m, "iteration_unc": u,
            "band": band, "band_pct": 100.0 * band / ref if ref else math.nan,
            "resolved": bool(math.isfinite(band) and abs(d) > band)}


def gci(phi: Sequence[float], cells: Sequence[float], fs: float = 1.25) -> dict[str, float] | None:
    """Grid convergence index of Celik et al. (2008) from three meshes, fine first.

    Parameters
    ----------
    phi : (phi_1, phi_2, phi_3)
        The quantity on the fine, medium and coarse mesh.
    cells : (N_1, N_2, N_3)
        Cell counts; the representative cell size is h = N^(-1/3) (same domain).
    fs : float
        Safety factor (1.25 for three meshes).

    Returns
    -------
    dict or None
        ``p`` (apparent order), ``phi_ext`` (Richardson extrapolation), ``e_a`` (relative change fine to
        medium), ``e_ext`` (relative error of the fine value against phi_ext) and ``gci_fine`` (all
        fractions, not %), ``in_range`` True; None when the convergence is not monotone (e32/e21 <= 0) or
        the changes vanish; ``p`` (negative), ``in_range`` False and ``divergent`` True when the changes grow
        with refinement; only ``p`` and ``in_range`` False when p lies outside :data:`P_RANGE` (not
        in the asymptotic range: no extrapolation, no GCI).

    Notes
    -----
    Celik et al., "Procedure for estimation and reporting of uncertainty due to discretization in CFD
    applications", J. Fluids Eng. 130 (2008) 078001: p from the fixed point
    p = |ln|e32/e21| + q(p)| / ln r21, q(p) = ln((r21^p - s)/(r32^p - s)), s = sign(e32/e21).
    """
    p1, p2, p3 = (float(x) for x in phi)
    h1, h2, h3 = (float(n) ** (-1.0 / 3.0) for n in cells)
    r21, r32 = h2 / h1, h3 / h2
    e21, e32 = p2 - p1, p3 - p2
    if e21 == 0.0 or e32 == 0.0 or e32 / e21 <= 0.0 or r21 <= 1.0 or r32 <= 1.0:
        return None
    s = 1.0
    if abs(e32 / e21) < 1.0:
        # the change grows as the mesh is refined (|phi1 - phi2| > |phi2 - phi3|): monotone but diverging. The
        # absolute value in Celik's p formula would turn this into a positive order and a GCI (a sequence whose
        # changes double per refinement gave p = 1, GCI 21 %, and an extrapolation further away); none is given
        return {"p": math.log(abs(e32 / e21)) / math.log(r21), "in_range": False, "divergent": True}
    p = abs(math.log(abs(e32 / e21))) / math.log(r21)
    for _ in range(200):
        q = math.log((r21**p - s) / (r32**p - s))
        p_new = abs(math.log(abs(e32 / e21)) + q) / math.log(r21)
        if abs(p_new - p) < 1e-12:
            p = p_new
            break
        p = p_new
    if not P_RANGE[0] <= p <= P_RANGE[1]:
        # far from the scheme's order (2): the three meshes are not in the asymptotic range (a 0.5 h^6 term gives
        # p = 6); Richardson's extrapolation means nothing then
        return {"p": p, "in_range": False}
    phi_ext = (r21**p * p1 - p2) / (r21**p - 1.0)
    e_a = abs((p1 - p2) / p1)
    return {"p": p, "phi_ext": phi_ext, "e_a": e_a, "e_ext": abs((phi_ext - p1) / phi_ext),
            "gci_fine": fs * e_a / (r21**p - 1.0), "in_range": True}


def _cells(case: Path) -> int | None:
    logf = case / "log.snappyHexMesh"
    if not logf.is_file():
        logf = case / "log.blockMesh"
    for line in reversed(logf.read_text().splitlines() if logf.is_file() else []):
        if "cells:" in line:
            return int(line.split("cells:")[1].split()[0])
        if "nCells:" in line:
            return int(line.split("nCells:")[1].split()[0])
    return None


def history_figure(cases: dict[str, Path], key: str = "cla_m2") -> Figure:
    fig = Figure(figsize=(7, 3.5))  # pyplot-free: no global backend switch, no figure registry
    ax = fig.subplots()
    lo, hi = math.inf, -math.inf
    for label, case in cases.items():
        man = json.loads((case / "manifest.json").read_text())
        co = coefficients(read_forces(case / "openfoam"), man)
        ax.plot(co["iteration"], co[key], label=label, lw=1.2)
        tail = co[key][len(co[key]) // 5:]  # zoom past the start-up transient
        lo, hi = min(lo, float(np.min(tail))), max(hi, float(np.max(tail)))
    if math.isfinite(lo) and hi > lo:
        pad = 0.15 * (hi - lo)
        ax.set_ylim(lo - pad, hi + pad)
    ax.set_xlabel("iteration")
    ax.set_ylabel(key)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def residual_figure(case: Path, title: str) -> Figure:
    p = next((case / "openfoam" / "postProcessing" / "solverInfo").glob("*/solverInfo.dat"))
    lines = [ln for ln in p.read_text().splitlines() if ln.strip()]
    header = [h for h in lines[1].lstrip("#").split("\t") if h.strip()]
    header = [h.strip() for h in header]
    rows = [ln.split("\t") for ln in lines[2:]]
    fig = Figure(figsize=(7, 3.5))  # pyplot-free: no global backend switch, no figure registry
    ax = fig.subplots()
    it = np.array([float(r[0]) for r in rows])
    for j, h in enumerate(header):
        if h.endswith("_initial"):
            ax.semilogy(it, np.array([float(r[j]) for r in rows]), label=h.replace("_initial", ""), lw=1)
    ax.set_xlabel("iteration")
    ax.set_ylabel("initial residual")
    ax.set_title(title, fontsize=9)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7, ncol=3)
    fig.tight_layout()
    return fig


def _verdict_word(r: dict[str, Any]) -> str:
    if r.get("diverged"):
        return "diverged"
    if r.get("converged"):
        return "converged"
    if r.get("statistically_steady"):
        return "steady mean (oscillates beyond the band, no drift)"
    return "not converged" if r.get("converged") is False else "-"


def write_report(out: Path, results: dict[str, dict[str, dict[str, Any]]]) -> Path:
    rows = []
    cols = ("status", "cells", "seconds", "iterations", "converged", "statistically_steady", "diverged") + KEYS
    for preset, res in results.items():
        for label, r in res.items():
            rows.append({"preset": preset, "case": label, **{k: r.get(k) for k in cols},
                         **{f"{k}_unc": r.get(f"{k}_unc") for k in BAND_KEYS}, "layer_coverage_pct": r.get("layer_coverage_pct"),
                         "checkmesh_ok": r.get("checkmesh_ok")})
    with (out / "summary.csv").open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    md = ["| preset | case | cells | layers % | checkMesh | run s | CLA m² | CDA m² | side area m² | balance front | "
          "yaw moment N·m | verdict |", "|---|---|---|---|---|---|---|---|---|---|---|---|"]

    def f(v: Any, fmt: str) -> str:
        return format(v, fmt) if isinstance(v, int | float) and math.isfinite(v) else "-"

    for r in rows:
        if r.get("diverged"):  # its coefficients are those of a lost field (1e8 m2): not printed as numbers
            r = {**r, **{k: None for k in KEYS}, **{f"{k}_unc": None for k in BAND_KEYS}}
        unc = {k: f(r.get(f"{k}_unc"), ".4f") for k in BAND_KEYS}
        md.append(f"| {r['preset']} | {r['case']} | {r['cells']} | {f(r['layer_coverage_pct'], '.1f')} | "
                  f"{'OK' if r['checkmesh_ok'] else ('FAILED' if r['checkmesh_ok'] is False else '-')} | {f(r['seconds'], '.0f')} | "
                  f"{f(r['cla_m2'], '.4f')} ± {unc['cla_m2']} | {f(r['cda_m2'], '.4f')} ± {unc['cda_m2']} | "
                  f"{f(r['side_area_m2'], '.4f')} ± {unc['side_area_m2']} | {f(r['balance_front'], '.3f')} ± {unc['balance_front']} | "
                  f"{f(r['yaw_moment_nm'], '.2f')} | {_verdict_word(r)} |")
    md += ["", "Differences with their noise band (mesh placement: half-cell shift; iteration: tail uncertainty; "
           "root sum of squares). 'resolved': |Δ| above the band.", "",
           "| preset | comparison | ΔCLA % (band) | ΔCDA % (band) | Δside area m² (band) | Δbalance points (band) |",
           "|---|---|---|---|---|---|"]
    for preset, res in results.items():
        for a, b, text, noise, means in PAIRS:
            if usable(res.get(a)) and usable(res.get(b)):
                c = compare(res, a, b, noise, placement_means=means)
                text = f"{text} (means of two grid placements)" if c["placement_means"] else text

                def cell(k: str, scale: float = 1.0, as_pct: bool = True, c: dict[str, Any] = c) -> str:
                    d = c[k]
                    v, bd = (d["delta_pct"], d["band_pct"]) if as_pct else (scale * d["delta"], scale * d["band"])
                    return f"{v:+.2f} (±{bd:.2f}){' resolved' if d['resolved'] else ''}"

                md.append(f"| {preset} | {text} | {cell('cla_m2')} | {cell('cda_m2')} | {cell('side_area_m2', 1.0, False)} | "
                          f"{cell('balance_front', 100.0, False)} |")
    cases_by_label: dict[str, dict[str, Any]] = {}
    for preset, res in results.items():
        for label, r in res.items():
            if usable(r) and r.get("cells"):
                cases_by_label.setdefault(label, {})[preset] = r
    study = [(lb, pr) for lb, pr in cases_by_label.items() if len(pr) >= 2]
    if study:
        md += ["", "Mesh study (Celik et al. 2008 GCI where three levels converge monotonically):", "",
               "| case | quantity | " + " | ".join(MESH_LEVELS) + " | p | extrapolated | GCI fine % |",
               "|---|---|" + "---|" * len(MESH_LEVELS) + "---|---|---|"]
        for lb, pr in study:
            for k in BAND_KEYS:
                vals = [f"{pr[m][k]:.4f} ({pr[m]['cells']})" if m in pr else "-" for m in MESH_LEVELS]
                levels = [m for m in reversed(MESH_LEVELS) if m in pr][:3]  # fine first
                g = gci([pr[m][k] for m in levels], [pr[m]["cells"] for m in levels]) if len(levels) == 3 else None
                if g and g["in_range"]:
                    tail = f"{g['p']:.2f} | {g['phi_ext']:.4f} | {100 * g['gci_fine']:.2f}"
                elif g and g.get("divergent"):
                    tail = "- | - | diverging (the change grows with refinement)"
                elif g:
                    tail = f"{g['p']:.3g} | - | p outside {P_RANGE[0]:g}-{P_RANGE[1]:g}: not in the asymptotic range"
                else:
                    tail = "- | - | " + ("not monotone" if len(levels) == 3 else "needs 3 levels")
                md.append(f"| {lb} | {k} | " + " | ".join(vals) + f" | {tail} |")
    p = out / "validation.md"
    p.write_text("\n".join(md) + "\n")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m cfdsetup.validation")
    ap.add_argument("-o", "--output", required=True)
    ap.add_argument("--preset", action="append", choices=("coarse", "medium", "default", "fine"))
    ap.add_argument("--case", action="append", help="only these case labels")
    ap.add_argument("--np", type=int, default=1, help="MPI ranks per case")
    ap.add_argument("--jobs", type=int, default=1, help="cases run at the same time (serial cases: one per core)")
    ap.add_argument("--iterations", type=int, help="override openfoam.iterations (finer meshes need more)")
    ap.add_argument("--report-only", action="store_true",
                    help="write the report from the cases already run under OUTPUT (every preset found, or --preset); "
                         "writes and runs nothing")
    a = ap.parse_args(argv)
    out = Path(a.output)
    if a.report_only:
        presets = a.preset or [m for m in MESH_LEVELS if (out / m).is_dir()]
        results = {pr: r for pr in presets if (r := existing_results(out, pr, a.case))}
        if not results:
            raise SystemExit(f"csm validation: no validation cases run under {out} (presets {', '.join(presets) or 'none'})")
    else:
        out.mkdir(parents=True, exist_ok=True)
        results = {pr: build_and_run(out, pr, a.case, a.np, a.iterations, a.jobs) for pr in (a.preset or ["coarse"])}
    (out / "results.json").write_text(json.dumps(results, indent=2, default=str) + "\n")
    rep = write_report(out, results)
    for pr in results:
        base = out / pr
        done = {lb: base / lb for lb, r in results[pr].items() if r["status"] == "done"}
        if done:
            for key in ("cla_m2", "cda_m2"):
                fig = history_figure(done, key)
                fig.savefig(out / f"history_{key}_{pr}.png", dpi=110)
            for lb, case in done.items():
                fig = residual_figure(case, f"{pr} / {lb}")
                fig.savefig(out / f"residuals_{lb}_{pr}.png", dpi=110)
    print(rep.read_text())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
