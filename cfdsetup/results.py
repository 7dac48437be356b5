"""Read an OpenFOAM case's forces and resolve them as a cornering engineer reads them.

Path axes at the reference point (CG ground point): drag opposite the path tangent, side force
toward the turn centre (turn sense), lift along the turn axis (+z up; downforce = -lift), all over
q = ½ρ(ΩR)² and the case's reference area. Body axes are the same yawed by the sideslip. The aero
balance is the front axle's share of the downforce from the moment about the car's lateral axis
through the CG ground point: D_f = (M_y + c D)/L, c = CG-to-rear distance (drag's moment included,
as in the forceCoeffs Cl(f) convention). Yaw and roll moments are in the turn sense (positive yaw
turns the car into the turn; positive roll leans it out of the turn).
"""

from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from vehdyn.errors import DataError

_NUM = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")


@dataclass(frozen=True, slots=True)
class ForceHistory:
    iteration: NDArray[np.float64]
    force_n: NDArray[np.float64]  #: (n, 3) total force, lab axes
    moment_nm: NDArray[np.float64]  #: (n, 3) total moment about the reference point, lab axes
    #: (n, 3) the pressure part of force_n, lab axes (nan where a file logs the total only)
    pressure_force_n: NDArray[np.float64] | None = None


def _read_dat(path: Path) -> NDArray[np.float64]:
    """Rows of an OpenFOAM ``.dat`` file: time, then every number (parentheses dropped).

    Tokens are parsed one by one, so ``nan``/``inf`` (a diverged solve) stay in their column instead
    of being skipped (which would shift the later components into the wrong columns); a token that is
    not a number, or a row with fewer than 4 numbers, raises :class:`DataError` naming the line. Columns
    kept: time, total, then the pressure vector when the row has it (OpenFOAM's ``(total) (pressure)
    (viscous)``; nan otherwise).
    """
    rows = []
    for ln, line in enumerate(path.read_text().splitlines(), 1):
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        try:
            vals = [float(x) for x in line.replace("(", " ").replace(")", " ").split()]
        except ValueError:
            raise DataError(f"{path}:{ln}: not a row of numbers: {line.strip()[:80]!r}") from None
        if len(vals) < 4:
            raise DataError(f"{path}:{ln}: {len(vals)} number(s), expected time and a 3-vector at least")
        rows.append(vals[:7] if len(vals) >= 7 else vals[:4] + [math.nan] * 3)
    if not rows:
        raise DataError(f"{path}: no data rows")
    return np.array(rows)


def _dat_files(tdir: Path, stem: str) -> list[Path]:
    """``stem.dat`` then OpenFOAM's restart files ``stem_<time>.dat`` in time order."""
    files = [tdir / f"{stem}.dat"] if (tdir / f"{stem}.dat").is_file() else []
    extra = [p for p in tdir.glob(f"{stem}_*.dat") if _NUM.fullmatch(p.stem[len(stem) + 1:])]
    return files + sorted(extra, key=lambda p: float(p.stem[len(stem) + 1:]))


def _merge(chunks: list[NDArray[np.float64]]) -> NDArray[np.float64]:
    """Concatenate row blocks; where an iteration repeats (a restart), the later block wins."""
    rows: dict[float, NDArray[np.float64]] = {}
    for c in chunks:
        for r in c:
            rows[float(r[0])] = r
    return np.array([rows[k] for k in sorted(rows)])


def read_forces(case_dir: Path, name: str = "forces_car") -> ForceHistory:
    """Force and moment history of the ``forces`` function object *name*.

    Restarts are merged: every time folder and OpenFOAM's ``force_<time>.dat`` files (written when a
    restart finds an old ``force.dat``) are read; a repeated iteration takes the latest values.
    """
    root = Path(case_dir) / "postProcessing" / name
    if not root.is_dir():
        raise DataError(f"{root}: no force output (did the solver run?)")
    fs, ms = [], []
    for tdir in sorted((p for p in root.iterdir() if p.is_dir() and _NUM.fullmatch(p.name)), key=lambda p: float(p.name)):
        fs += [_read_dat(f) for f in _dat_files(tdir, "force")]
        ms += [_read_dat(f) for f in _dat_files(tdir, "moment")]
    if not fs or not ms:
        raise DataError(f"{root}: no {'force' if not fs else 'moment'}.dat")
    f = _merge(fs)
    m = _merge(ms)
    n = min(len(f), len(m))
    return ForceHistory(f[:n, 0], f[:n, 1:4], m[:n, 1:4], f[:n, 4:7])


def coefficients(hist: ForceHistory, man: dict[str, Any]) -> dict[str, NDArray[np.float64]]:
    """Per-iteration coefficients and areas from a force history and the case's manifest."""
    ref = man["reference"]
    q = float(ref["dynamic_pressure_pa"])
    a_ref = float(ref["area_m2"])
    tang = np.array(ref["path_tangent"], dtype=float)
    centre = np.array(ref["to_centre"], dtype=float)
    head = np.array(ref["heading"], dtype=float)
    lat = np.cross([0.0, 0.0, 1.0], head)  # body y (left)
    # turn sense from the geometry, the same rule for a turn and its straight twin: +1 when the centre
    # lies on the car's left (left turn), -1 on its right
    s = 1.0 if float(np.cross(head, centre)[2]) >= 0.0 else -1.0
    f, m = hist.force_n, hist.moment_nm
    L = float(ref["wheelbase_m"])
    c = float(ref["cg_to_rear_m"])
    qa = q * a_ref
    with np.errstate(invalid="ignore", over="ignore", divide="ignore"):  # a diverged run: nan/inf propagate
        drag = -(f @ tang)
        side = f @ centre
        lift = f[:, 2]
        down = -lift
        my = m @ lat
        bal = np.where(np.abs(down) > 1e-12, (my + c * down) / L / down, np.nan)
        return {
            "iteration": hist.iteration,
            "cla_m2": down / q, "cda_m2": drag / q, "side_area_m2": side / q,
            "cl": lift / qa, "cd": drag / qa, "cs": side / qa,
            "cd_body": -(f @ head) / qa, "cs_body": (f @ lat) / qa * (1.0 if s > 0 else -1.0),
            "downforce_n": down, "drag_n": drag, "side_force_n": side,
            "balance_front": bal,
            "cop_from_front_axle_m": L * (1.0 - bal),
            "yaw_moment_nm": s * m[:, 2],
            "roll_moment_nm": -s * (m @ head),
            "pitch_moment_nm": my,
        }


#: the quantities the convergence verdict watches
CONVERGENCE_KEYS = ("cla_m2", "cda_m2", "side_area_m2", "balance_front")


@dataclass(frozen=True, slots=True, kw_only=True)
class ConvergenceCriteria:
    """When a steady RANS force history counts as converged (see :func:`verdict`).

    Defaults: 150 iterations at least (a SIMPLE start-up transient of the coarse skidpad lasts
    ~100-150 iterations); the mean over the last 20 % (50 iterations at least) is the result; over
    that tail every watched quantity stays within ±2 % of its mean (the band, which sees oscillation)
    and a straight line fitted over the last 50 % (100 iterations at least) changes by at most 1 % over
    that window (the slope test, which sees slow drift the band misses). Relative tests use
    max(|mean|, floor): areas floor 0.05 m² (a straight car's side force is ~0), the aero balance is
    a fraction and is tested absolutely (floor 1: ±2 points band, 1 point drift). The side force is
    judged against the drag area as well (``scale_with``): s = max(|side|, floor, |CDA|). Relative to
    itself a small side force never converges (the demo car's coarse skidpad: -0.049 m² moving by
    ±0.008 m², i.e. ±0.6 N on 70 N of drag, fails a ±2 % band of 0.05 m², i.e. ±0.07 N).
    """

    min_iterations: int = 150
    tail_fraction: float = 0.2
    min_tail: int = 50
    window_fraction: float = 0.5
    min_window: int = 100
    band: float = 0.02
    drift: float = 0.01
    floors: tuple[tuple[str, float], ...] = (("cla_m2", 0.05), ("cda_m2", 0.05), ("side_area_m2", 0.05),
                                             ("balance_front", 1.0))
    #: (quantity, partner): the quantity's relative tests use max(|mean|, floor, |partner's mean|)
    scale_with: tuple[tuple[str, str], ...] = (("side_area_m2", "cda_m2"),)

    def __post_init__(self) -> None:
        from vehdyn.errors import ConfigError

        for name, v, lo, hi in (("tail_fraction", self.tail_fraction, 0.0, 1.0), ("window_fraction", self.window_fraction, 0.0, 1.0),
                                ("band", self.band, 0.0, 1.0), ("drift", self.drift, 0.0, 1.0)):
            if not lo < v <= hi:
                raise ConfigError(f"convergence {name} = {v!r}: must be in ({lo:g}, {hi:g}]")
        for name, n in (("min_iterations", self.min_iterations), ("min_tail", self.min_tail), ("min_window", self.min_window)):
            if n < 2:
                raise ConfigError(f"convergence {name} = {n!r}: must be an integer >= 2")

    def floor(self, key: str) -> float:
        return dict(self.floors).get(key, 0.05)


@dataclass(frozen=True, slots=True)
class Verdict:
    """Outcome of :func:`verdict`: the flag, the reasons against it, and per-quantity statistics."""

    converged: bool
    diverged: bool
    reasons: tuple[str, ...]  #: empty when converged
    tail: int  #: iterations averaged
    window: int  #: iterations of the slope test
    mean: dict[str, float]  #: tail mean
    std: dict[str, float]  #: tail standard deviation
    half_range: dict[str, float]  #: (max - min)/2 over the tail
    drift: dict[str, float]  #: fitted change over the slope window (signed, same unit as the quantity)
    uncertainty: dict[str, float]  #: iteration uncertainty of the tail mean (see :func:`verdict`)
    #: no drift, enough finite iterations, only the band failed: a steady RANS that oscillates about a
    #: stationary mean (finer meshes: shedding wheels); its tail mean is usable with ``uncertainty``
    statistically_steady: bool = False

    @property
    def text(self) -> str:
        if self.converged:
            return "converged"
        if self.statistically_steady:
            return ("not converged, but statistically steady (no drift; the mean is stationary, the iterations "
                    "oscillate: use the tail mean with its uncertainty): " + "; ".join(self.reasons))
        return "not converged: " + "; ".join(self.reasons)


def verdict(co: dict[str, NDArray[np.float64]], crit: ConvergenceCriteria | None = None,
            force_n: NDArray[np.float64] | None = None) -> Verdict:
    """Convergence verdict of a coefficient history (:func:`coefficients`).

    Parameters
    ----------
    co : dict
        Per-iteration arrays; the keys of :data:`CONVERGENCE_KEYS` are tested.
    crit : ConvergenceCriteria, optional
        Thresholds (defaults documented on the class).
    force_n : (n, 3) array, optional
        Raw force history [N]: any non-finite value or |F| > 1e6 N marks the run diverged.

    Returns
    -------
    Verdict

    Notes
    -----
    Converged means: at least ``min_iterations`` iterations; every value finite; over the tail of
    k = max(min_tail, tail_fraction n) iterations each quantity x stays within ``band`` · s of its
    tail mean, s = max(|mean|, floor) (and the partner's |mean| for ``scale_with``); and the least-squares slope b over the window of
    w = max(min_window, window_fraction n) iterations gives |b| w <= ``drift`` · s.

    The iteration uncertainty of a tail mean is U = max((max - min)/2 over the tail, |b| k): half
    the oscillation range (the usual estimate of the iterative error of a steady RANS that
    oscillates, e.g. Eça & Hoekstra 2014) or, when it drifts, the change the trend makes over the
    averaged tail, whichever is larger.
    """
    crit = crit or ConvergenceCriteria()
    n = len(co["iteration"])
    k = min(n, max(crit.min_tail, int(math.ceil(crit.tail_fraction * n))))
    w = min(n, max(crit.min_window, int(math.ceil(crit.window_fraction * n))))
    reasons: list[str] = []
    band_only = True  # every reason so far is a band excursion (see Verdict.statistically_steady)
    diverged = False
    if force_n is not None and len(force_n):
        if not np.all(np.isfinite(force_n)):
            diverged = True
            reasons.append("non-finite forces (nan/inf): the solve diverged")
        elif float(np.abs(force_n).max()) > 1e6:
            diverged = True
            reasons.append("|F| > 1e6 N: the solve diverged")
    if diverged:
        band_only = False
    if n < crit.min_iterations:
        band_only = False
        reasons.append(f"{n} iteration(s), fewer than the {crit.min_iterations} a verdict needs")
    stats: dict[str, dict[str, float]] = {x: {} for x in ("mean", "std", "half_range", "drift", "uncertainty")}
    partner = dict(crit.scale_with)
    tail_means = {key: float(np.mean(np.asarray(co[key], dtype=float)[-k:])) if n else math.nan for key in CONVERGENCE_KEYS}
    for key in CONVERGENCE_KEYS:
        arr = np.asarray(co[key], dtype=float)
        tail = arr[-k:] if n else arr
        if n == 0 or not np.all(np.isfinite(tail)):
            for d in stats.values():
                d[key] = math.nan
            if n and not diverged:
                reasons.append(f"{key} not finite over the tail")
            band_only = False
            continue
        mean = float(np.mean(tail))
        hr = 0.5 * float(np.ptp(tail))
        win = arr[-w:]
        if len(win) >= 2 and np.all(np.isfinite(win)):
            x = np.arange(len(win), dtype=float)
            slope = float(np.polyfit(x, win, 1)[0])
        else:
            slope = math.nan
        stats["mean"][key] = mean
        stats["std"][key] = float(np.std(tail))
        stats["half_range"][key] = hr
        stats["drift"][key] = slope * len(win)
        stats["uncertainty"][key] = max(hr, abs(slope) * k) if math.isfinite(slope) else math.nan
        scale = max(abs(mean), crit.floor(key))
        if key in partner and math.isfinite(tail_means.get(partner[key], math.nan)):
            scale = max(scale, abs(tail_means[partner[key]]))
        dev = float(np.max(np.abs(tail - mean)))
        if dev > crit.band * scale:
            reasons.append(f"{key} leaves the ±{100 * crit.band:g} % band over the last {k} iterations "
                           f"(max deviation {100 * dev / scale:.2f} %)")
        if not math.isfinite(slope) or abs(slope) * len(win) > crit.drift * scale:
            band_only = False
            reasons.append(f"{key} drifts {100 * slope * len(win) / scale:+.2f} % over the last {len(win)} iterations "
                           f"(limit {100 * crit.drift:g} %)")
    return Verdict(converged=not reasons, diverged=diverged, reasons=tuple(reasons), tail=k, window=w, **stats,
                   statistically_steady=band_only and n > 0)


def iterations_to_converge(co: dict[str, NDArray[np.float64]], crit: ConvergenceCriteria | None = None,
                           step: int = 10) -> int | None:
    """First iteration count N (a multiple of *step*) from which the verdict stays converged.

    The verdict is applied to every prefix of N, N + step, ... iterations up to the whole history; the
    answer is the smallest N after which no longer prefix is unconverged (a plateau left later does
    not count). None when the full history is not converged.
    """
    n = len(co["iteration"])
    ns = list(range(step, n, step)) + [n]
    ok = [verdict({k: v[:m] for k, v in co.items()}, crit).converged for m in ns]
    if not ok or not ok[-1]:
        return None
    first = len(ok) - 1
    while first > 0 and ok[first - 1]:
        first -= 1
    return int(co["iteration"][ns[first] - 1])


def read_mesh_report(case_dir: Path) -> dict[str, Any] | None:
    """``csm_mesh_report.json`` that Allrun writes after meshing (layer coverage, checkMesh), or None."""
    p = Path(case_dir) / "csm_mesh_report.json"
    if not p.is_file():
        return None
    try:
        rep = json.loads(p.read_text())
    except ValueError:
        raise DataError(f"{p}: not valid JSON") from None
    return rep if isinstance(rep, dict) else None


def read_yplus(case_dir: Path) -> dict[str, dict[str, float]]:
    """Last y+ statistics per wall patch from the ``yPlus`` function object: {patch: {min, max, average}}."""
    root = Path(case_dir) / "postProcessing" / "yPlus"
    out: dict[str, dict[str, float]] = {}
    if not root.is_dir():
        return out
    for tdir in sorted((p for p in root.iterdir() if p.is_dir() and _NUM.fullmatch(p.name)), key=lambda p: float(p.name)):
        f = tdir / "yPlus.dat"
        if not f.is_file():
            continue
        for line in f.read_text().splitlines():
            parts = line.split()
            if len(parts) >= 5 and not line.lstrip().startswith("#"):
                try:
                    out[parts[1]] = {"min": float(parts[2]), "max": float(parts[3]), "average": float(parts[4])}
                except ValueError:
                    continue
    return out


def summarize(case_dir: Path, tail_fraction: float = 0.2, crit: ConvergenceCriteria | None = None) -> dict[str, Any]:
    """Tail mean of every coefficient, with the convergence verdict and the tail uncertainty.

    Keys: every coefficient of :func:`coefficients` (tail mean; nan when the tail holds non-finite
    values) with ``_std`` (tail standard deviation); for the watched quantities also ``_unc`` (the
    iteration uncertainty of the mean, :func:`verdict`) and ``_drift``; ``converged``,
    ``statistically_steady`` (no drift, only the band fails: the tail mean is usable), ``diverged``,
    ``verdict`` (text with the reasons); ``iterations``, ``tail_iterations``; the mesh report
    (``layer_coverage_pct``, ``checkmesh_ok``) and wall y+ averages when the case has them.
    """
    case_dir = Path(case_dir)
    mp = case_dir.parent / "manifest.json"
    if not mp.is_file():
        mp = case_dir / "manifest.json"
    if not mp.is_file():
        raise DataError(f"{case_dir}: no manifest.json next to the case (was it written by csm case?)")
    man = json.loads(mp.read_text())
    hist = read_forces(case_dir)
    co = coefficients(hist, man)
    if crit is None:
        crit = ConvergenceCriteria(tail_fraction=tail_fraction)
    v = verdict(co, crit, hist.force_n)
    n = len(hist.iteration)
    k = v.tail
    out: dict[str, Any] = {"iterations": int(hist.iteration[-1]) if n else 0, "tail_iterations": k}
    for key, arr in co.items():
        if key == "iteration":
            continue
        tail = arr[-k:]
        finite = bool(np.all(np.isfinite(tail)))
        out[key] = float(np.mean(tail)) if finite else math.nan
        out[key + "_std"] = float(np.std(tail)) if finite else math.nan
    for key in CONVERGENCE_KEYS:
        out[key + "_unc"] = v.uncertainty[key]
        out[key + "_drift"] = v.drift[key]
    out["converged"] = v.converged
    out["statistically_steady"] = v.statistically_steady
    out["diverged"] = v.diverged
    out["verdict"] = v.text
    out["straight"] = bool(man["straight"])
    out["radius_m"] = man["radius_m"]
    out["speed_m_s"] = man["speed_m_s"]
    rep = read_mesh_report(case_dir)
    if rep is not None:
        out["layer_coverage_pct"] = rep.get("layer_coverage_pct")
        out["checkmesh_ok"] = rep.get("checkmesh_ok")
        out["layer_quality"] = rep.get("layer_quality")
    yp = read_yplus(case_dir)
    if yp:
        out["yplus_average"] = {p: d["average"] for p, d in yp.items()}
    # walls csm meshed without prism layers (the wings from medium up): their y+ is the snapped cell's
    out["unlayered_parts"] = sorted(n for n, d in man.get("mesh", {}).get("part_layers", {}).items() if not d["layers"])
    return out
