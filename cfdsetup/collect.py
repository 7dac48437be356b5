"""Collect a sweep's force coefficients into an aeromap (``aeromap.csv``) and plots.

Each built case of ``sweep.csv`` is read by :func:`cfdsetup.results.summarize` (tail means over the
last ``tail_fraction`` of the iterations, with its convergence verdict). ``aeromap.csv`` has one row
per case with results: the operating point and pose as posed in the CFD (SI, radians; sideslip and
roll include the sweep's extra offsets), the coefficients (path axes at the reference point, q =
½ρ(ΩR)²; downforce-positive CLA, side force toward the turn centre, aero balance as the front
axle's share of the downforce, moments in the turn sense), the convergence verdict
(:func:`cfdsetup.results.verdict`: band and slope tests on CLA, CDA, side force and balance, with its
reasons in ``verdict``) and the iteration uncertainty of each tail mean (``*_unc``), and for a
cornering case the change against its straight-line reference (same car, ride heights and speed),
with the two cases' uncertainties combined (``delta_*_unc``, root sum of squares).

Plots (matplotlib, no pyplot state; every figure function returns the Figure): CLA and aero balance
over front/rear ride height, the change against the straight-line case, coefficients against
radius or speed; error bars are the iteration uncertainties, unconverged cases are drawn as red
crosses.
"""

from __future__ import annotations

import json
import logging
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from vehdyn.errors import ConfigError, DataError
from vehdyn.fsutil import csv_text, write_if_changed

from .results import summarize
from .sweep import read_sweep_csv

log = logging.getLogger(__name__)

AEROMAP_CSV = "aeromap.csv"
PLOTS_DIR = "plots"
COEFFICIENTS = ("cla_m2", "cda_m2", "side_area_m2", "balance_front", "cop_from_front_axle_m", "yaw_moment_nm",
                "roll_moment_nm", "pitch_moment_nm", "cl", "cd", "cs", "cd_body", "cs_body", "downforce_n", "drag_n",
                "side_force_n")
#: coefficients with an iteration uncertainty (``*_unc``) from the verdict
UNC_KEYS = ("cla_m2", "cda_m2", "side_area_m2", "balance_front")
AEROMAP_COLUMNS = (
    "name", "kind", "run_status", "converged", "statistically_steady", "diverged", "iterations", "tail_iterations",
    "direction", "radius_m", "curvature_1_m", "speed_m_s", "lateral_accel_g", "yaw_rate_rad_s",
    "ride_height_front_m", "ride_height_rear_m", "sideslip_rad", "roll_rad", "steer_inner_rad", "steer_outer_rad",
    "extra_yaw_rad", "extra_roll_rad", "extra_steer_rad", "fan_speed_fraction",
    *COEFFICIENTS, "balance_front_pct", "cla_m2_std", "cda_m2_std", "side_area_m2_std",
    "cla_m2_unc", "cda_m2_unc", "side_area_m2_unc", "balance_front_unc", "verdict",
    "straight_case", "delta_cla_m2", "delta_cda_m2", "delta_side_area_m2", "delta_balance_front",
    "delta_cla_pct", "delta_cda_pct", "delta_cla_m2_unc", "delta_cda_m2_unc", "delta_side_area_m2_unc",
    "delta_balance_front_unc", "case_dir",
)


@dataclass(frozen=True, slots=True, kw_only=True)
class CollectReport:
    """What ``csm collect`` read and wrote."""

    aeromap: pd.DataFrame
    csv_path: Path
    plots: tuple[Path, ...]
    missing: tuple[tuple[str, str], ...]  #: (case, why) for built cases without force output
    not_converged: tuple[str, ...]


def _f(text: str | None) -> float:
    return float(text) if text not in (None, "") else math.nan


def _run_status(case: Path) -> str:
    st = case / "csm_status.json"
    if st.is_file():
        try:
            return str(json.loads(st.read_text()).get("status", "unknown"))
        except ValueError:
            return "unknown"
    return "done" if (case / "csm_done").is_file() else "not_run"


def _row(r: Mapping[str, str], sm: Mapping[str, Any], status: str) -> dict[str, Any]:
    straight = r["kind"] == "straight"
    # a straight reference posed as its turn (sweep straight_reference: turn) has the turn's sideslip, roll, steer
    level = straight and r.get("straight_pose") != "turn"
    yaw_x = math.radians(_f(r["extra_yaw_deg"]) if r["extra_yaw_deg"] else 0.0)
    roll_x = math.radians(_f(r["extra_roll_deg"]) if r["extra_roll_deg"] else 0.0)
    steer_x = math.radians(_f(r["extra_steer_deg"]) if r["extra_steer_deg"] else 0.0)
    radius = math.nan if straight else float(sm["radius_m"])
    out: dict[str, Any] = {
        "name": r["name"], "kind": r["kind"], "run_status": status, "converged": bool(sm["converged"]),
        "statistically_steady": bool(sm.get("statistically_steady", False)), "diverged": bool(sm["diverged"]),
        "iterations": int(sm["iterations"]), "tail_iterations": int(sm["tail_iterations"]),
        "direction": r["direction"] or None, "radius_m": radius, "curvature_1_m": 0.0 if straight else 1.0 / radius,
        "speed_m_s": float(sm["speed_m_s"]),
        "lateral_accel_g": 0.0 if straight else _f(r["op_lateral_accel_g"]),
        "yaw_rate_rad_s": 0.0 if straight else _f(r["op_yaw_rate_rad_s"]),
        "ride_height_front_m": _f(r["ride_height_front_m"]), "ride_height_rear_m": _f(r["ride_height_rear_m"]),
        "sideslip_rad": (0.0 if level else _f(r["op_sideslip_rad"])) + yaw_x,
        "roll_rad": (0.0 if level else _f(r["op_roll_rad"])) + roll_x,
        "steer_inner_rad": (0.0 if level else _f(r["op_steer_inner_rad"])) + steer_x,
        "steer_outer_rad": (0.0 if level else _f(r["op_steer_outer_rad"])) + steer_x,
        "extra_yaw_rad": yaw_x, "extra_roll_rad": roll_x, "extra_steer_rad": steer_x,
        # swept fan speed (blank in sweep.csv, and NaN here, where the sweep leaves the base case's fans)
        "fan_speed_fraction": _f(r.get("fan_speed_fraction")),
        "straight_case": r.get("straight_case") or None, "case_dir": r["case_dir"],
    }
    for k in COEFFICIENTS:
        out[k] = float(sm[k])
    for k in ("cla_m2", "cda_m2", "side_area_m2"):
        out[f"{k}_std"] = float(sm[f"{k}_std"])
    for k in UNC_KEYS:
        out[f"{k}_unc"] = float(sm[f"{k}_unc"])
    out["verdict"] = str(sm["verdict"])
    out["balance_front_pct"] = 100.0 * out["balance_front"]
    return out


def _deltas(rows: list[dict[str, Any]]) -> None:
    by_name = {r["name"]: r for r in rows}
    for r in rows:
        ref = by_name.get(r["straight_case"] or "")
        if r["kind"] != "corner" or ref is None:
            continue
        for k in UNC_KEYS:
            r[f"delta_{k}"] = r[k] - ref[k]
            r[f"delta_{k}_unc"] = math.hypot(r[f"{k}_unc"], ref[f"{k}_unc"])
        for k in ("cla_m2", "cda_m2"):
            r[f"delta_{k.split('_')[0]}_pct"] = 100.0 * (r[k] / ref[k] - 1.0) if ref[k] != 0.0 else math.nan


def collect(out_dir: str | Path, *, tail_fraction: float = 0.2, plots: bool = True) -> CollectReport:
    """Read every built case of a sweep; write ``aeromap.csv`` (and the plots under ``plots/``).

    Parameters
    ----------
    out_dir : path
        The sweep folder.
    tail_fraction : float
        Share of the iterations averaged (the converged tail) [-], in (0, 1].
    plots : bool
        Also write the PNG plots.

    Returns
    -------
    CollectReport
        The aeromap as a DataFrame (columns :data:`AEROMAP_COLUMNS`), the written paths, cases
        without results and cases that did not converge (kept in the table, flagged).
    """
    if not 0.0 < tail_fraction <= 1.0:
        raise ConfigError(f"tail_fraction = {tail_fraction!r}: must be in (0, 1]")
    out = Path(out_dir).resolve()
    rows: list[dict[str, Any]] = []
    missing: list[tuple[str, str]] = []
    for r in read_sweep_csv(out):
        if r["status"] != "built":
            continue
        case = out / r["case_dir"] / "openfoam"
        status = _run_status(case)
        try:
            sm = summarize(case, tail_fraction=tail_fraction)
        except DataError as exc:
            missing.append((r["name"], f"{status}: {exc}"))
            continue
        row = _row(r, sm, status)
        row.update(_radiator_columns(case, tail_fraction))
        rows.append(row)
    if missing:
        log.warning("%d case(s) without force output (not run or failed early): %s", len(missing),
                    ", ".join(n for n, _ in missing[:8]) + (" ..." if len(missing) > 8 else ""))
    _deltas(rows)
    notconv = tuple(r["name"] for r in rows if not r["converged"])
    if notconv:
        log.warning("%d case(s) did not converge (flagged converged=false in %s): %s", len(notconv), AEROMAP_CSV,
                    ", ".join(notconv[:8]) + (" ..." if len(notconv) > 8 else ""))
    csv_path = out / AEROMAP_CSV
    # per-radiator columns (cooling flow), after the fixed ones, for the radiators any case has
    columns = AEROMAP_COLUMNS + tuple(sorted({k for row in rows for k in row} - set(AEROMAP_COLUMNS)))
    write_if_changed(csv_path, csv_text(rows, columns))
    df = pd.DataFrame(rows, columns=list(columns))
    written: list[Path] = []
    if plots and rows:
        written = write_plots(df, out / PLOTS_DIR)
    return CollectReport(aeromap=df, csv_path=csv_path, plots=tuple(written), missing=tuple(missing),
                         not_converged=notconv)


#: cooling-flow quantities of each radiator in aeromap.csv: column cooling_<radiator name>_<key>
RADIATOR_COLUMNS = ("mean_velocity_m_s", "volume_flow_m3_s", "mass_flow_kg_s", "pressure_drop_pa", "drag_n")


def _radiator_columns(case: Path, tail_fraction: float) -> dict[str, float]:
    """cooling_<radiator name>_<quantity> of one case (cfdsetup.cooling; empty without radiators)."""
    mp = case.parent / "manifest.json"
    if not mp.is_file():
        return {}
    man = json.loads(mp.read_text(encoding="utf-8"))
    if not man.get("radiators"):
        return {}
    from .cooling import radiator_results

    tang = np.asarray(man["reference"]["path_tangent"], dtype=float)
    out: dict[str, float] = {}
    try:
        rads = radiator_results(case, man, tail_fraction=tail_fraction)
    except DataError as exc:
        log.warning("%s: no radiator output (%s)", case.parent.name, exc)
        return {}
    for rr in rads:
        vals = {k: float(rr[k]) for k in RADIATOR_COLUMNS if k != "drag_n"}
        vals["drag_n"] = -float(np.dot(rr["force_n"], tang))
        for k in RADIATOR_COLUMNS:
            out[f"cooling_{rr['name']}_{k}"] = vals[k]
    return out


def read_aeromap_table(path: str | Path) -> pd.DataFrame:
    """``aeromap.csv`` as a DataFrame (numbers as floats, flags as booleans)."""
    p = Path(path)
    if p.is_dir():
        p = p / AEROMAP_CSV
    if not p.is_file():
        raise DataError(f"{p}: no aeromap.csv (csm collect DIR writes it)")
    df = pd.read_csv(p)
    for k in ("converged", "statistically_steady", "diverged"):
        if k in df:  # statistically_steady: aeromaps collected before 2026-12-15 lack it
            df[k] = df[k].astype(str).str.lower() == "true"
    return df


# ----------------------------------------------------------------------------------------------
# plots
# ----------------------------------------------------------------------------------------------

def _groups(df: pd.DataFrame, keys: Sequence[str]) -> list[tuple[tuple[Any, ...], pd.DataFrame]]:
    if df.empty:
        return []
    return [((k,) if not isinstance(k, tuple) else k, g) for k, g in df.groupby(list(keys), sort=True, dropna=False)]


def _flag_unconverged(ax: Any, x: Any, y: Any, converged: Any) -> None:
    """Red crosses over the points whose case did not converge (the legend says so once)."""
    bad = ~np.asarray(converged, dtype=bool)
    if bad.any():
        ax.scatter(np.asarray(x, float)[bad], np.asarray(y, float)[bad], marker="x", color="red", s=70, zorder=5,
                   label="not converged")


def _unc(g: pd.DataFrame, col: str) -> Any:
    """Iteration uncertainty of a plotted column (same unit as the column), or None."""
    if col == "balance_front_pct":
        return 100.0 * g["balance_front_unc"].to_numpy(float)
    if col.startswith("delta_") and col.endswith("_pct"):
        k = {"delta_cla_pct": "cla_m2", "delta_cda_pct": "cda_m2"}[col]
        ref = g[k].to_numpy(float) - g[f"delta_{k}"].to_numpy(float)
        with np.errstate(divide="ignore", invalid="ignore"):
            return 100.0 * g[f"delta_{k}_unc"].to_numpy(float) / np.abs(ref)
    if f"{col}_unc" in g:
        return g[f"{col}_unc"].to_numpy(float)
    return None


def plot_ride_height_map(df: pd.DataFrame, max_groups: int = 4) -> Figure:
    """CLA and aero balance over front/rear ride height, one column per (radius, speed).

    Ride heights in mm on the axes (edge); markers are the cases, filled contours where at least
    three cases span an area.
    """
    corner = df[df["kind"] == "corner"]
    groups = sorted(_groups(corner, ("radius_m", "speed_m_s")), key=lambda kg: -len(kg[1]))[:max_groups]
    groups.sort(key=lambda kg: kg[0])
    ncol = max(1, len(groups))
    fig = Figure(figsize=(4.2 * ncol, 7.0), layout="constrained")
    axes = fig.subplots(2, ncol, squeeze=False)
    for j, (key, g) in enumerate(groups or [((math.nan, math.nan), corner)]):
        x = 1000.0 * g["ride_height_front_m"].to_numpy(float)
        y = 1000.0 * g["ride_height_rear_m"].to_numpy(float)
        for i, (col, label) in enumerate((("cla_m2", "CLA [m²]"), ("balance_front_pct", "balance front [%]"))):
            ax = axes[i, j]
            z = g[col].to_numpy(float)
            ok = np.isfinite(z)
            if ok.sum() >= 3 and np.ptp(x[ok]) > 0 and np.ptp(y[ok]) > 0:
                try:
                    cs = ax.tricontourf(x[ok], y[ok], z[ok], levels=12, cmap="viridis")
                    fig.colorbar(cs, ax=ax, label=label)
                except (ValueError, RuntimeError):  # collinear points: markers only
                    pass
            sc = ax.scatter(x, y, c=z, cmap="viridis", edgecolors="k", s=36, zorder=3)
            if not ax.collections[:-1]:
                fig.colorbar(sc, ax=ax, label=label)
            _flag_unconverged(ax, x, y, g["converged"])
            ax.set_xlabel("ride height front [mm]")
            ax.set_ylabel("ride height rear [mm]")
            ax.set_title(f"R = {key[0]:g} m, V = {key[1]:g} m/s" if np.isfinite(key[0]) else label)
    fig.suptitle("CLA and aero balance over ride height (cornering cases)")
    return fig


def plot_vs_straight(df: pd.DataFrame) -> Figure:
    """Change of CLA, CDA (in %) and side-force area against the matching straight-line case, over radius."""
    c = df[(df["kind"] == "corner") & np.isfinite(df["delta_cla_pct"].astype(float))]
    fig = Figure(figsize=(11.0, 3.8), layout="constrained")
    axes = fig.subplots(1, 3)
    for ax, (col, label) in zip(axes, (("delta_cla_pct", "ΔCLA vs straight [%]"), ("delta_cda_pct", "ΔCDA vs straight [%]"),
                                       ("delta_side_area_m2", "Δ side-force area [m²]")), strict=True):
        if not c.empty:
            yerr = _unc(c, col)
            if yerr is not None:
                ax.errorbar(c["radius_m"], c[col], yerr=yerr, fmt="none", ecolor="0.4", elinewidth=0.8, capsize=2)
            sc = ax.scatter(c["radius_m"], c[col], c=c["speed_m_s"], cmap="plasma", edgecolors="k", s=36, zorder=3)
            _flag_unconverged(ax, c["radius_m"], c[col], c["converged"])
            r = c["radius_m"].to_numpy(float)
            if r.min() > 0 and r.max() / r.min() > 10.0:
                ax.set_xscale("log")
            ax.axhline(0.0, color="0.5", lw=0.8)
            fig.colorbar(sc, ax=ax, label="speed [m/s]")
        ax.set_xlabel("path radius [m]")
        ax.set_ylabel(label)
    fig.suptitle("Cornering against the straight-line case (same car, ride heights, speed; bars: iteration uncertainty)")
    return fig


def plot_coefficients(df: pd.DataFrame, x: str = "speed_m_s") -> Figure:
    """CLA, CDA, side-force area and aero balance of the cornering cases against radius or speed."""
    if x not in ("radius_m", "speed_m_s"):
        raise ConfigError(f"x = {x!r}: must be radius_m or speed_m_s")
    other = "speed_m_s" if x == "radius_m" else "radius_m"
    corner = df[df["kind"] == "corner"]
    fig = Figure(figsize=(10.0, 7.0), layout="constrained")
    axes = fig.subplots(2, 2).ravel()
    groups = _groups(corner, (other, "ride_height_front_m", "ride_height_rear_m"))
    quantities = (("cla_m2", "CLA [m²]"), ("cda_m2", "CDA [m²]"), ("side_area_m2", "side-force area [m²] (toward centre)"),
                  ("balance_front_pct", "aero balance front [%]"))
    for ax, (col, label) in zip(axes, quantities, strict=True):
        for key, g in groups:
            g = g.sort_values(x)
            unit = "m/s" if other == "speed_m_s" else "m"
            ax.errorbar(g[x], g[col], yerr=_unc(g, col), marker="o", capsize=2,
                        label=f"{other.split('_')[0]} {key[0]:g} {unit}, h {1000 * key[1]:g}/{1000 * key[2]:g} mm")
            _flag_unconverged(ax, g[x], g[col], g["converged"])
        ax.set_xlabel("path radius [m]" if x == "radius_m" else "speed [m/s]")
        ax.set_ylabel(label)
        if x == "radius_m" and not corner.empty and corner[x].min() > 0 and corner[x].max() / corner[x].min() > 10.0:
            ax.set_xscale("log")
    if 0 < len(groups) <= 8:
        axes[0].legend(fontsize=7)
    fig.suptitle(f"Coefficients against {'radius' if x == 'radius_m' else 'speed'} (cornering cases)")
    return fig


def write_plots(df: pd.DataFrame, plot_dir: Path) -> list[Path]:
    """Write the plots that the data supports; returns their paths."""
    plot_dir.mkdir(parents=True, exist_ok=True)
    out: list[Path] = []
    corner = df[df["kind"] == "corner"]

    def save(fig: Figure, name: str) -> None:
        p = plot_dir / name
        fig.savefig(p, dpi=110, metadata={"Software": None})
        out.append(p)

    if len(corner[["ride_height_front_m", "ride_height_rear_m"]].drop_duplicates()) >= 2:
        save(plot_ride_height_map(df), "ride_height_map.png")
    if np.isfinite(df["delta_cla_pct"].astype(float)).any():
        save(plot_vs_straight(df), "vs_straight.png")
    n_r = corner["radius_m"].nunique()
    n_v = corner["speed_m_s"].nunique()
    if n_r >= 2:
        save(plot_coefficients(df, "radius_m"), "coefficients_vs_radius.png")
    if n_v >= 2 or (n_r < 2 and not corner.empty):
        save(plot_coefficients(df, "speed_m_s"), "coefficients_vs_speed.png")
    return out
