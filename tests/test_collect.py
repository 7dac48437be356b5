"""csm collect: aeromap.csv from synthetic force histories with known coefficients, flags, plots."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from matplotlib.figure import Figure

from cfdsetup.collect import AEROMAP_COLUMNS, collect, plot_coefficients, plot_ride_height_map, plot_vs_straight, read_aeromap_table
from cfdsetup.sweep import SweepSpec, build_sweep

from .conftest import CASES

OVER = {"mesh": {"preset": "coarse"}, "solvers": ["openfoam"], "openfoam": {"iterations": 5}}
CLA = {"corner": 3.0, "straight": 3.2}  # m2, downforce-positive
CDA = {"corner": 1.4, "straight": 1.3}
SIDE = 0.25  # m2 toward the centre
BAL = 0.45  # front share of the downforce
N_IT = 300  # above the verdict's 150-iteration minimum


def write_forces(case: Path, kind: str, wobble: float = 0.0) -> None:
    """force.dat/moment.dat of constant coefficients (plus an optional oscillation) in the case's axes."""
    man = json.loads((case / "manifest.json").read_text())
    ref = man["reference"]
    q = ref["dynamic_pressure_pa"]
    tang, centre, head = (np.array(ref[k]) for k in ("path_tangent", "to_centre", "heading"))
    lat = np.cross([0.0, 0.0, 1.0], head)
    L, c = ref["wheelbase_m"], ref["cg_to_rear_m"]
    d = case / "openfoam" / "postProcessing" / "forces_car" / "0"
    d.mkdir(parents=True)
    fl, ml = ["# Time (total_x total_y total_z)"], ["# Time (total_x total_y total_z)"]
    for it in range(1, N_IT + 1):
        w = 1.0 + wobble * math.sin(it)
        down = CLA[kind] * q * w
        side = SIDE * q if kind == "corner" else 0.0
        f = -CDA[kind] * q * tang + side * centre - down * np.array([0.0, 0.0, 1.0])
        my = (BAL * L - c) * down  # balance = (M_y + c D)/(L D)
        m = my * lat + np.array([0.0, 0.0, 12.0])
        fl.append(f"{it}\t({f[0]:.12e} {f[1]:.12e} {f[2]:.12e})\t(0 0 0)\t(0 0 0)")
        ml.append(f"{it}\t({m[0]:.12e} {m[1]:.12e} {m[2]:.12e})\t(0 0 0)\t(0 0 0)")
    (d / "force.dat").write_text("\n".join(fl) + "\n")
    (d / "moment.dat").write_text("\n".join(ml) + "\n")
    (case / "openfoam" / "csm_done").touch()


@pytest.fixture(scope="module")
def swept(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("collect")
    s = SweepSpec.from_mapping({"name": "col", "base": str(CASES / "skidpad.yaml"), "overrides": OVER,
                                "points": {"grid": {"speed_m_s": [10.0, 11.0], "ride_height_front_m": [0.03, 0.035]}},
                                "straight_reference": True}, CASES)
    rep = build_sweep(s, out)
    assert len(rep.built) == 8
    for n in rep.built:
        kind = "straight" if n.startswith("s_") else "corner"
        if n == "c_v10_hf30":
            continue  # never run: reported missing
        write_forces(out / "cases" / n, kind, wobble=0.2 if n == "c_v11_hf30" else 0.0)
    return out


def test_aeromap_values_from_known_forces(swept) -> None:
    rep = collect(swept, plots=False)
    df = rep.aeromap
    assert list(df.columns) == list(AEROMAP_COLUMNS)
    assert rep.missing and rep.missing[0][0] == "c_v10_hf30" and "not_run" in rep.missing[0][1]
    assert sorted(df["name"]) == ["c_v10_hf35", "c_v11_hf30", "c_v11_hf35", "s_v10_hf30_hr35", "s_v10_hf35_hr35",
                                  "s_v11_hf30_hr35", "s_v11_hf35_hr35"]
    r = df.set_index("name")
    # the coefficients come back exactly (12 significant digits written: rel 1e-9)
    tol = dict(rel=1e-9)
    assert r.loc["c_v11_hf35", "cla_m2"] == pytest.approx(CLA["corner"], **tol)
    assert r.loc["c_v11_hf35", "cda_m2"] == pytest.approx(CDA["corner"], **tol)
    assert r.loc["c_v11_hf35", "side_area_m2"] == pytest.approx(SIDE, **tol)
    assert r.loc["c_v11_hf35", "balance_front_pct"] == pytest.approx(100 * BAL, **tol)
    assert r.loc["s_v11_hf35_hr35", "cla_m2"] == pytest.approx(CLA["straight"], **tol)
    # change against the matching straight-line case: (3.0/3.2 - 1) = -6.25 %, (1.4/1.3 - 1) = +7.69 %
    assert r.loc["c_v11_hf35", "straight_case"] == "s_v11_hf35_hr35"
    assert r.loc["c_v11_hf35", "delta_cla_pct"] == pytest.approx(-6.25, rel=1e-8)
    assert r.loc["c_v11_hf35", "delta_cda_pct"] == pytest.approx(100 * (1.4 / 1.3 - 1), rel=1e-8)
    assert math.isnan(r.loc["s_v11_hf35_hr35", "delta_cla_pct"])
    # operating point with the case: yaw rate V/R, curvature 1/R; straight: curvature 0
    assert r.loc["c_v11_hf35", "yaw_rate_rad_s"] == pytest.approx(11.0 / 8.125, rel=1e-12)
    assert r.loc["c_v11_hf35", "curvature_1_m"] == pytest.approx(1 / 8.125, rel=1e-12)
    assert r.loc["s_v11_hf35_hr35", "curvature_1_m"] == 0.0
    # the oscillating case is flagged, the steady ones converge
    assert rep.not_converged == ("c_v11_hf30",)
    assert bool(r.loc["c_v11_hf35", "converged"]) and not bool(r.loc["c_v11_hf30", "converged"])
    assert "band" in r.loc["c_v11_hf30", "verdict"] and r.loc["c_v11_hf35", "verdict"] == "converged"
    # iteration uncertainty: 0 for a constant history; half the sampled range of 3.0 (1 + 0.2 sin i) over
    # the 60-iteration tail for the wobbling one (the sampled extremes of sin(i) over 60 integers reach
    # 0.99 of the amplitude: 0.2 * 3.0 * [0.99, 1])
    assert r.loc["c_v11_hf35", "cla_m2_unc"] == pytest.approx(0.0, abs=1e-9)
    assert 0.99 * 0.6 <= r.loc["c_v11_hf30", "cla_m2_unc"] <= 0.6 + 1e-9
    # the change against straight carries both cases' uncertainties (root sum of squares)
    assert r.loc["c_v11_hf30", "delta_cla_m2_unc"] == pytest.approx(r.loc["c_v11_hf30", "cla_m2_unc"], rel=1e-9)
    back = read_aeromap_table(swept)
    assert len(back) == 7 and back["converged"].dtype == bool
    assert np.isfinite(back[["cla_m2", "cda_m2", "side_area_m2", "balance_front"]].to_numpy()).all()


def test_collect_is_idempotent(swept) -> None:
    collect(swept, plots=False)
    p = swept / "aeromap.csv"
    m = p.stat().st_mtime_ns
    collect(swept, plots=False)
    assert p.stat().st_mtime_ns == m


def test_plots_return_figures(swept, tmp_path) -> None:
    rep = collect(swept, plots=True)
    df = rep.aeromap
    for fig in (plot_ride_height_map(df), plot_vs_straight(df), plot_coefficients(df, "speed_m_s"),
                plot_coefficients(df, "radius_m")):
        assert isinstance(fig, Figure) and fig.axes
    names = sorted(p.name for p in rep.plots)
    assert names == ["coefficients_vs_speed.png", "ride_height_map.png", "vs_straight.png"]
    assert all(p.stat().st_size > 1000 for p in rep.plots)


def test_cli_collect(swept, capsys) -> None:
    from cfdsetup.sweep_cli import collect_main

    assert collect_main([str(swept), "--no-plots"]) == 0
    out = capsys.readouterr().out
    assert "7 case(s)" in out and "1 not converged" in out and "1 without results" in out


def test_references_posed_as_their_turns_carry_the_turns_pose(tmp_path: Path) -> None:
    # straight_reference: turn: each corner's change is read against its own posed reference, and that
    # reference's row carries the turn's roll, sideslip and steer (a level reference's are zero) on a straight
    # line (curvature, yaw rate and lateral acceleration zero)
    s = SweepSpec.from_mapping({"name": "posed", "base": str(CASES / "skidpad.yaml"), "overrides": OVER,
                                "points": {"grid": {"speed_m_s": [10.0, 11.0]}}, "straight_reference": "turn"}, CASES)
    out = tmp_path / "sw"
    rep = build_sweep(s, out)
    assert rep.built == ("c_v10", "c_v11", "t_v10", "t_v11")
    for n in rep.built:
        write_forces(out / "cases" / n, "straight" if n.startswith("t_") else "corner")
    r = collect(out, plots=False).aeromap.set_index("name")
    for v in ("v10", "v11"):
        c, t = r.loc[f"c_{v}"], r.loc[f"t_{v}"]
        assert c["straight_case"] == f"t_{v}" and t["kind"] == "straight"
        for k in ("roll_rad", "sideslip_rad", "steer_inner_rad", "steer_outer_rad"):
            assert t[k] == c[k] and abs(c[k]) > 1e-3, k  # the turn's, not zero
        assert t["curvature_1_m"] == 0.0 and t["yaw_rate_rad_s"] == 0.0 and t["lateral_accel_g"] == 0.0
        assert c["delta_cla_pct"] == pytest.approx(100 * (CLA["corner"] / CLA["straight"] - 1), rel=1e-8)


def test_aeromap_has_per_radiator_columns(tmp_path: Path) -> None:
    # a sweep of the cooling case: each radiator's flow in its own columns (the same numbers csm results gives)
    from cfdsetup.cooling import radiator_results

    s = SweepSpec.from_mapping({"name": "cool", "base": str(CASES / "skidpad_cooling.yaml"), "overrides": OVER,
                                "points": {"grid": {"speed_m_s": [10.0, 11.0]}}, "straight_reference": False}, CASES)
    out = tmp_path / "sw"
    rep = build_sweep(s, out)
    for k, n in enumerate(sorted(rep.built)):
        case = out / "cases" / n
        write_forces(case, "corner")
        man = json.loads((case / "manifest.json").read_text())
        for j, r in enumerate(man["radiators"]):
            d = case / "openfoam" / "postProcessing" / f"core_{r['name']}" / "0"
            d.mkdir(parents=True)
            u = (3.0 + k + 0.5 * j) * np.asarray(r["normal"])
            d.joinpath("volFieldValue.dat").write_text("".join(f"{i} ({u[0]} {u[1]} {u[2]})\n" for i in range(1, N_IT + 1)))
    df = collect(out, plots=False).aeromap
    cols = [c for c in df.columns if c.startswith("cooling_")]
    assert cols == sorted(cols) and len(cols) == 2 * 5
    assert list(df.columns[:len(AEROMAP_COLUMNS)]) == list(AEROMAP_COLUMNS)
    for _, row in df.iterrows():
        case = out / row["case_dir"]
        want = {r["name"]: r for r in radiator_results(case / "openfoam", json.loads((case / "manifest.json").read_text()))}
        for name, r in want.items():
            assert row[f"cooling_{name}_mass_flow_kg_s"] == pytest.approx(r["mass_flow_kg_s"], rel=1e-9)
            assert row[f"cooling_{name}_drag_n"] > 0.0
    # left and right differ as written (0.5 m/s more through radiator_R)
    assert (df["cooling_radiator_R_mean_velocity_m_s"] - df["cooling_radiator_L_mean_velocity_m_s"]).to_numpy() == \
        pytest.approx(0.5, rel=1e-9)
