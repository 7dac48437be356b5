"""The convergence verdict and the tail uncertainty (cfdsetup.results) on synthetic force histories.

Every history is built from known coefficients in the case's own axes (a left turn: path tangent +y,
centre -x), so the expected verdict and the expected tail statistics are known in closed form.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from cfdsetup.results import ConvergenceCriteria, coefficients, iterations_to_converge, read_forces, summarize, verdict
from vehdyn.errors import ConfigError, DataError

Q_PA = 0.5 * 1.225 * 11.0**2
L_M, C_M = 1.53, 0.7
MAN = {"straight": False, "omega_z_rad_s": 11.0 / 8.125, "radius_m": 8.125, "speed_m_s": 11.0,
       "reference": {"dynamic_pressure_pa": Q_PA, "area_m2": 1.0, "path_tangent": [0.0, 1.0, 0.0],
                     "to_centre": [-1.0, 0.0, 0.0], "heading": [0.0, 1.0, 0.0], "wheelbase_m": L_M, "cg_to_rear_m": C_M}}
CLA, CDA, SIDE, BAL = 3.0, 1.4, 0.25, 0.45


def forces(cla: np.ndarray, cda: float = CDA, side: float = SIDE, bal: float = BAL) -> tuple[np.ndarray, np.ndarray]:
    """Force [N] and moment [N m] rows (lab axes) for per-iteration CLA and constant CDA, side area, balance."""
    n = len(cla)
    down = np.asarray(cla) * Q_PA
    f = np.zeros((n, 3))
    f[:, 1] = -cda * Q_PA  # drag opposite the path tangent (+y)
    f[:, 0] = -side * Q_PA  # toward the centre (-x)
    f[:, 2] = -down
    lat = np.array([-1.0, 0.0, 0.0])  # body y (left) for heading +y
    my = (bal * L_M - C_M) * down  # balance = (M_y + c D)/(L D)
    m = my[:, None] * lat[None, :]
    return f, m


def write_case(root: Path, f: np.ndarray, m: np.ndarray, fmt: str = "{:.12e}") -> Path:
    case = root / "openfoam"
    d = case / "postProcessing" / "forces_car" / "0"
    d.mkdir(parents=True)
    (root / "manifest.json").write_text(json.dumps(MAN))

    def rows(a: np.ndarray) -> str:
        out = ["# Time (total_x total_y total_z) (pressure_x pressure_y pressure_z) (viscous_x viscous_y viscous_z)"]
        for i, v in enumerate(a, 1):
            c = " ".join(fmt.format(x) if math.isfinite(x) else ("nan" if math.isnan(x) else ("inf" if x > 0 else "-inf"))
                         for x in v)
            out.append(f"{i}\t({c})\t({c})\t(0 0 0)")
        return "\n".join(out) + "\n"

    (d / "force.dat").write_text(rows(f))
    (d / "moment.dat").write_text(rows(m))
    return case


def co_of(cla: np.ndarray, **kw) -> dict[str, np.ndarray]:
    f, m = forces(cla, **kw)
    from cfdsetup.results import ForceHistory

    return coefficients(ForceHistory(np.arange(1.0, len(cla) + 1), f, m), MAN)


def test_steady_history_converges_with_exact_means(tmp_path) -> None:
    # a constant history: converged, and the tail means are the coefficients it was built from
    # (12 significant digits written: rel 1e-9)
    cla = np.full(400, CLA)
    f, m = forces(cla)
    sm = summarize(write_case(tmp_path, f, m))
    assert sm["converged"] and not sm["diverged"] and sm["verdict"] == "converged"
    assert sm["statistically_steady"]  # a converged history is also statistically steady
    for k, v in (("cla_m2", CLA), ("cda_m2", CDA), ("side_area_m2", SIDE), ("balance_front", BAL)):
        assert sm[k] == pytest.approx(v, rel=1e-9), k
        assert sm[k + "_unc"] == pytest.approx(0.0, abs=1e-9 * v), k


def test_uncertainty_is_half_range_of_an_oscillation() -> None:
    # CLA = 3 (1 + 0.01 sin): inside the 2 % band, no trend; U = half range = 0.03 (the sine peaks
    # are sampled at integers, so the sampled half range is within 0.1 % of the amplitude over 80 samples)
    it = np.arange(1, 401)
    co = co_of(CLA * (1.0 + 0.01 * np.sin(it)))
    v = verdict(co)
    assert v.converged, v.text
    assert v.uncertainty["cla_m2"] == pytest.approx(0.03, rel=1e-3)
    assert abs(v.drift["cla_m2"]) < 0.005 * CLA  # a sine over 200 samples fits a near-zero slope


def test_small_side_force_is_judged_against_the_drag() -> None:
    # the demo car's coarse skidpad: side area -0.049 m2 moving by +-0.008 m2 while CDA is 0.94 m2. Against
    # itself (floor 0.05 m2) that is a 16 % excursion, never converged; against the drag area it is 0.85 %,
    # inside the 2 % band. Built from known forces: f_x is the side force (toward the centre -x)
    from cfdsetup.results import ForceHistory

    it = np.arange(1, 501, dtype=float)
    f, m = forces(np.full(500, CLA), cda=0.94)
    f[:, 0] = -(-0.049 + 0.008 * np.sin(0.7 * it)) * Q_PA
    co = coefficients(ForceHistory(it, f, m), MAN)
    assert co["side_area_m2"][-100:].mean() == pytest.approx(-0.049, abs=1e-3)
    v = verdict(co)
    assert v.converged, v.text
    alone = verdict(co, ConvergenceCriteria(scale_with=()))
    assert not alone.converged and any("side_area_m2 leaves" in r for r in alone.reasons), alone.reasons
    # a side force swinging by 5 % of the drag is still refused with the drag as its scale
    f[:, 0] = -(-0.049 + 0.05 * np.sin(0.7 * it)) * Q_PA
    co = coefficients(ForceHistory(it, f, m), MAN)
    assert any("side_area_m2 leaves" in r for r in verdict(co).reasons)


@pytest.mark.parametrize("case, expect", [
    ("slow_drift", "drifts"),  # 1.6 % over the window, each tail point within the band: the old test passed it
    ("oscillation", "band"),  # ±5 % around the mean
    ("plateau_left", "drifts"),  # converged at 300, then CLA falls 3.4 % (the audit's skidpad)
    ("too_few", "fewer than"),  # 100 iterations of a constant: not enough to say anything
    ("one_iteration", "fewer than"),
])
def test_unconverged_histories_are_named(case, expect) -> None:
    n = 500
    it = np.arange(1, n + 1, dtype=float)
    if case == "slow_drift":
        cla = CLA * (1.0 - 0.016 * (it - 250) / 250)  # 0.8 % over the 100-iteration tail: inside ±2 %
    elif case == "oscillation":
        cla = CLA * (1.0 + 0.05 * np.sin(0.3 * it))
    elif case == "plateau_left":
        cla = np.where(it < 375, CLA, CLA * (1.0 - 0.034 * np.minimum(1.0, (it - 375) / 125)))
    elif case == "too_few":
        cla = np.full(100, CLA)
    else:
        cla = np.full(1, CLA)
    v = verdict(co_of(cla))
    assert not v.converged
    assert any(expect in r for r in v.reasons), v.reasons
    # only the oscillation about a stationary mean is statistically steady (its tail mean is usable)
    assert v.statistically_steady is (case == "oscillation"), (case, v.reasons)
    assert ("statistically steady" in v.text) is (case == "oscillation")
    if case == "oscillation":
        # carried as the half range; sampled every 0.3 rad a peak is missed by at most 1 - cos(0.15) = 1.1 %
        assert v.uncertainty["cla_m2"] == pytest.approx(0.05 * CLA, rel=0.012)
    if case == "slow_drift":
        # the tail alone is inside the band: only the slope test sees it
        assert not any("band" in r for r in v.reasons)
        assert v.drift["cla_m2"] == pytest.approx(-0.016 * CLA, rel=0.02)  # line over the last 250 iterations


@pytest.mark.parametrize("bad", ["nan_all", "nan_one_component", "inf", "huge"])
def test_diverged_forces_never_converge(tmp_path, bad) -> None:
    # issue 16: nan forces gave converged=true with CLA = CDA = 0 and one nan component shifted the
    # columns; now the run is diverged, not converged, and its coefficients are nan
    cla = np.full(400, CLA)
    f, m = forces(cla)
    if bad == "nan_all":
        f[-30:] = math.nan
    elif bad == "nan_one_component":
        f[-30:, 0] = math.nan
    elif bad == "inf":
        f[-1, 2] = math.inf
    else:
        f[-5:, 1] = -2e6
    case = write_case(tmp_path, f, m)
    h = read_forces(case)
    assert h.force_n.shape == (400, 3)
    if bad == "nan_one_component":
        # the other components keep their columns
        assert np.isnan(h.force_n[-1, 0]) and h.force_n[-1, 1] == pytest.approx(-CDA * Q_PA, rel=1e-9)
    sm = summarize(case)
    assert sm["diverged"] and not sm["converged"] and not sm["statistically_steady"]
    assert "diverged" in sm["verdict"]
    if bad != "huge":
        assert math.isnan(sm["cla_m2"]) or bad == "nan_one_component"
        assert math.isnan(sm["side_area_m2"]) or bad == "inf"


def test_unreadable_row_is_refused(tmp_path) -> None:
    f, m = forces(np.full(200, CLA))
    case = write_case(tmp_path, f, m)
    p = case / "postProcessing" / "forces_car" / "0" / "force.dat"
    p.write_text(p.read_text() + "201\t(1 2 x) (0 0 0)\n")
    with pytest.raises(DataError, match="force.dat:202"):
        read_forces(case)


def test_iterations_to_converge_finds_the_settled_start() -> None:
    # exponential approach CLA = 3 (1 - 0.2 exp(-i/40)): the band (2 %) and the drift (1 % over the
    # window) hold once 0.2 e^(-N/40) is small against them; the answer must be where the verdict
    # stays converged, checked against a brute-force scan of every prefix
    it = np.arange(1, 801, dtype=float)
    co = co_of(CLA * (1.0 - 0.2 * np.exp(-it / 40.0)))
    n = iterations_to_converge(co, step=10)
    assert n is not None and 150 <= n < 800
    assert verdict({k: v[:n] for k, v in co.items()}).converged
    assert not verdict({k: v[:n - 10] for k, v in co.items()}).converged
    assert iterations_to_converge(co_of(CLA * (1.0 + 0.05 * np.sin(0.3 * it)))) is None


def test_criteria_are_validated() -> None:
    with pytest.raises(ConfigError, match="band"):
        ConvergenceCriteria(band=0.0)
    with pytest.raises(ConfigError, match="min_iterations"):
        ConvergenceCriteria(min_iterations=1)


def test_results_mark_the_walls_meshed_without_layers(tmp_path, capsys) -> None:
    # the wings are bare from medium up: `csm results` says so beside their y+ (the snapped cell's, not the
    # y+ 40 stack's), and only for the parts the manifest gives 0 layers
    from cfdsetup.cli import results_main

    f, m = forces(np.full(400, CLA))
    case = write_case(tmp_path, f, m)
    man = MAN | {"mesh": {"part_layers": {"body": {"layers": 3}, "front_wing": {"layers": 0}}}}
    (tmp_path / "manifest.json").write_text(json.dumps(man))
    d = case / "postProcessing" / "yPlus" / "0"
    d.mkdir(parents=True)
    (d / "yPlus.dat").write_text("# Time patch min max average\n400 body 5 90 41.5\n400 front_wing 20 300 95.2\n")
    assert summarize(case)["unlayered_parts"] == ["front_wing"]
    assert results_main([str(tmp_path)]) == 0
    line = next(x for x in capsys.readouterr().out.splitlines() if "y+ average" in x)
    assert line.endswith("body 42, front_wing 95 (no layers)")
