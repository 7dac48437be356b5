"""Radiators in a team car's case: posed core, fitted resistance, OpenFOAM zone + fvOptions, refusals."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest
import trimesh
import yaml

from cfdsetup.case import prepare_case, write_case
from cfdsetup.config import CURVE_MU_PA_S, CURVE_RHO_KG_M3, CaseConfig
from vehdyn.cli import main as csm
from vehdyn.errors import ConfigError, GeometryError

from .cad_car import team_case, to_cad
from .conftest import CASES

#: a core in free air ahead of the left sidepod, beside the monocoque (tests/cad_car.py): 30 mm thick along x
CORE_LO, CORE_HI = (-0.30, 0.31, 0.13), (-0.27, 0.45, 0.39)
CURVE = {"velocity_m_s": [2.0, 4.0, 6.0, 8.0], "pressure_drop_pa": [26.0, 76.0, 150.0, 248.0]}


def _core(lo=CORE_LO, hi=CORE_HI) -> trimesh.Trimesh:
    b = trimesh.creation.box(extents=np.subtract(hi, lo))
    b.apply_translation(np.add(lo, hi) / 2)
    return b


def _raw(tmp_path: Path, core: trimesh.Trimesh | None = None, porous: dict | None = None) -> dict:
    raw = team_case(tmp_path, repair=True)
    raw["vehicle"] = str(CASES / "vehicles" / "ets_table1.yaml")
    path = tmp_path / "cad" / "radiator_core_l.stl"
    path.write_bytes(trimesh.exchange.stl.export_stl(to_cad(core if core is not None else _core())))
    raw["geometry"]["parts"].append({"name": "radiator_l", "file": str(path), "unit": "mm", "role": "radiator",
                                     "porous": porous if porous is not None else {"pressure_drop_curve": CURVE}})
    return raw


def test_radiator_is_posed_fitted_and_written_as_a_porous_zone(tmp_path: Path) -> None:
    raw = _raw(tmp_path)
    ctx = prepare_case(CaseConfig.from_mapping(raw, tmp_path))
    (rad,) = ctx.radiators
    # the core's normal is the car's rearward axis after the pose (yaw, roll), to round-off
    assert np.allclose(rad.axes.normal, -np.asarray(ctx.pose.heading), atol=0.02)
    assert rad.axes.thickness_m == pytest.approx(0.03, rel=1e-6)
    # the fit by hand: least squares (weights 1/dp) of dp = a V + b V^2, then d = a/(mu L), f = 2 b/(rho L)
    v, dp = np.array(CURVE["velocity_m_s"]), np.array(CURVE["pressure_drop_pa"])
    w = 1 / dp
    (a, b), *_ = np.linalg.lstsq(np.c_[v, v * v] * w[:, None], dp * w, rcond=None)
    assert rad.coefficients.darcy_1_m2 == pytest.approx(a / (CURVE_MU_PA_S * 0.03), rel=1e-6)
    assert rad.coefficients.forchheimer_1_m == pytest.approx(2 * b / (CURVE_RHO_KG_M3 * 0.03), rel=1e-6)
    out = write_case(ctx, tmp_path / "case")
    of = out / "openfoam"
    fvo = (of / "system" / "fvOptions").read_text()
    assert "cellZone        radiator_l;" in fvo and "DarcyForchheimer" in fvo
    snappy = (of / "system" / "snappyHexMeshDict").read_text()
    block = re.search(r"radiator_l\s*\{[^}]*cellZoneInside inside;", snappy)
    assert block and "patchInfo" not in block.group(0)
    # a zone is no wall: not in the car's forces, no boundary condition for it
    control = (of / "system" / "controlDict").read_text()
    patches = re.search(r"forces_car\s*\{.*?patches\s*\(([^)]*)\)", control, re.S)
    assert patches and "radiator_l" not in patches.group(1).split()
    assert "core_radiator_l" in control
    assert "radiator_l" not in (of / "0.orig" / "Urel").read_text()
    man = json.loads((out / "manifest.json").read_text())
    (m,) = man["radiators"]
    assert m["name"] == "radiator_l" and m["face_area_m2"] == pytest.approx(0.14 * 0.26, rel=1e-6)


def test_cooling_results_from_the_core_velocity(tmp_path: Path) -> None:
    from cfdsetup.cooling import radiator_results

    raw = _raw(tmp_path)
    out = write_case(prepare_case(CaseConfig.from_mapping(raw, tmp_path)), tmp_path / "case")
    man = json.loads((out / "manifest.json").read_text())
    n = np.array(man["radiators"][0]["normal"])
    pp = out / "openfoam" / "postProcessing" / "core_radiator_l" / "0"
    pp.mkdir(parents=True)
    u = 4.0 * n + np.array([0.0, 0.0, 0.3])  # 4 m/s through the core, a little tangential flow
    pp.joinpath("volFieldValue.dat").write_text(
        "# Time volAverage(Urel)\n" + "".join(f"{i} ({u[0]} {u[1]} {u[2]})\n" for i in range(1, 101)))
    (r,) = radiator_results(out / "openfoam", man)
    rho = man["reference"]["air_density_kg_m3"]
    a, t = man["radiators"][0]["face_area_m2"], man["radiators"][0]["thickness_m"]
    d, f, mu = (man["radiators"][0][k] for k in ("darcy_1_m2", "forchheimer_1_m", "mu_pa_s"))
    assert r["mean_velocity_m_s"] == pytest.approx(4.0 + 0.3 * n[2], rel=1e-9)
    assert r["mass_flow_kg_s"] == pytest.approx(rho * r["mean_velocity_m_s"] * a, rel=1e-9)
    un = r["mean_velocity_m_s"]
    assert r["pressure_drop_pa"] == pytest.approx((mu * d + 0.5 * rho * f * un) * un * t, rel=1e-9)
    # the supplier curve at ~4 m/s gave 76 Pa (the solver's air is a little denser and more viscous)
    assert 60.0 < r["pressure_drop_pa"] < 90.0
    # the air pushes the core downstream (rearward): a drag on the car, F = dp A n
    assert np.allclose(r["force_n"], r["pressure_drop_pa"] * a * n, rtol=1e-12)
    assert -float(np.dot(r["force_n"], man["reference"]["path_tangent"])) > 0.0


def test_radiator_inside_a_solid_part_refused(tmp_path: Path) -> None:
    raw = _raw(tmp_path, core=_core((-0.80, 0.32, 0.15), (-0.77, 0.44, 0.38)))  # inside side_pod_l
    with pytest.raises(GeometryError, match="radiator_l: the core intersects part side_pod_l"):
        prepare_case(CaseConfig.from_mapping(raw, tmp_path))


def test_radiator_outside_the_car_refused(tmp_path: Path) -> None:
    raw = _raw(tmp_path, core=_core((0.5, 0.9, 0.13), (0.53, 1.05, 0.39)))
    with pytest.raises(GeometryError, match="outside the car's envelope"):
        prepare_case(CaseConfig.from_mapping(raw, tmp_path))


def test_radiator_with_mrf_refused(tmp_path: Path) -> None:
    raw = _raw(tmp_path)
    raw["openfoam"] = {"formulation": "mrf"}
    with pytest.raises(ConfigError, match="mrf.*radiator_l.*use srf"):
        CaseConfig.from_mapping(raw, tmp_path)


@pytest.mark.parametrize(("porous", "msg"), [
    ({"pressure_drop_curve": {"velocity_m_s": [5.0], "pressure_drop_pa": [150.0]}}, "at least 2"),
    ({"pressure_drop_curve": {"velocity_m_s": [2.0, 4.0], "pressure_drop_pa": [100.0, 120.0]}}, "both terms must be > 0"),
    ({"darcy_1_m2": -5.0}, "darcy_1_m2 = -5"),
])
def test_bad_radiator_refused_by_the_cli_nothing_written(tmp_path: Path, capsys, porous: dict, msg: str) -> None:
    raw = _raw(tmp_path, porous=porous)
    y = tmp_path / "team.yaml"
    y.write_text(yaml.safe_dump(raw), encoding="utf-8")
    rc = csm(["case", str(y), "-o", str(tmp_path / "out")])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and re.search(msg, err[0]) and "porous" in err[0]
    assert not (tmp_path / "out").exists()


def test_star_macro_has_the_porous_region_and_parses(tmp_path: Path) -> None:
    import javalang

    raw = _raw(tmp_path)
    ctx = prepare_case(CaseConfig.from_mapping(raw, tmp_path))
    out = write_case(ctx, tmp_path / "case")
    (java,) = (out / "starccm").glob("*.java")
    src = java.read_text()
    tree = javalang.parse.parse(src)
    calls = [m for _p, m in tree.filter(javalang.tree.MethodInvocation) if m.member == "porousRegion"]
    assert len(calls) == 1 and calls[0].arguments[0].value == '"radiator_l"'
    # the core's system: x along the posed normal
    (rad,) = ctx.radiators
    m = re.search(r'localCs\("Core_radiator_l", new double\[\] \{[^}]*\}, new double\[\] \{([^}]*)\}', src)
    assert m and np.allclose([float(x) for x in m.group(1).split(",")], rad.axes.normal, atol=1e-12)
    # P_v = mu d, P_i = rho f / 2 with the solver's air
    rho = ctx.cfg.vehicle.aero.air_density_kg_m3
    pi = 0.5 * rho * rad.coefficients.forchheimer_1_m
    lit = [float(a.value) for a in calls[0].arguments[2:4]]
    assert lit[1] == pytest.approx(pi, rel=1e-11)
    # the core is no car wall in the force reports
    walls = re.search(r"private Collection<Boundary> carWalls\(\) \{(.*?)return out;", src, re.S)
    assert walls and "radiator_l" not in walls.group(1)


def test_summary_and_results_list_the_radiator(tmp_path: Path, capsys) -> None:
    raw = _raw(tmp_path)
    out = write_case(prepare_case(CaseConfig.from_mapping(raw, tmp_path)), tmp_path / "case")
    summary = (out / "summary.txt").read_text()
    assert "radiator_l" in summary and "fitted to the pressure-drop curve" in summary
    # a solved case, faked: forces of the walls and the core's mean velocity for 50 iterations
    man = json.loads((out / "manifest.json").read_text())
    of = out / "openfoam"
    for fo in ["forces_car"] + [f"forces_{n}" for n, p in man["parts"].items() if p["role"] != "radiator"]:
        d = of / "postProcessing" / fo / "0"
        d.mkdir(parents=True)
        d.joinpath("force.dat").write_text("".join(f"{i} (10 20 -300) (0 0 0) (0 0 0)\n" for i in range(1, 51)))
        d.joinpath("moment.dat").write_text("".join(f"{i} (1 2 3) (0 0 0) (0 0 0)\n" for i in range(1, 51)))
    n = np.array(man["radiators"][0]["normal"])
    d = of / "postProcessing" / "core_radiator_l" / "0"
    d.mkdir(parents=True)
    d.joinpath("volFieldValue.dat").write_text("".join(f"{i} ({3 * n[0]} {3 * n[1]} {3 * n[2]})\n" for i in range(1, 51)))
    assert csm(["results", str(out), "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    (r,) = res["radiators"]
    assert r["mean_velocity_m_s"] == pytest.approx(3.0, rel=1e-9) and r["mass_flow_kg_s"] > 0
    assert csm(["results", str(out)]) == 0
    assert "radiator_l" in capsys.readouterr().out


def _fan_part(tmp_path: Path, speed: float | None = None) -> dict:
    # a 20 mm fan disc right behind the core (free air ahead of the sidepod)
    path = tmp_path / "cad" / "fan_l.stl"
    path.write_bytes(trimesh.exchange.stl.export_stl(to_cad(_core((-0.33, 0.31, 0.13), (-0.31, 0.45, 0.39)))))
    fan: dict = {"curve": {"flow_m3_s": [0.0, 0.1, 0.2], "pressure_rise_pa": [250.0, 170.0, 90.0]}}
    if speed is not None:
        fan["speed_fraction"] = speed
    return {"name": "fan_l", "file": str(path), "unit": "mm", "role": "fan", "fan": fan}


def test_fan_off_by_default_and_on_at_speed(tmp_path: Path) -> None:
    raw = _raw(tmp_path)
    raw["geometry"]["parts"].append(_fan_part(tmp_path))
    ctx = prepare_case(CaseConfig.from_mapping(raw, tmp_path))
    (fz,) = ctx.fans
    assert fz.curve is None  # off: no source, the disc is plain air
    out = write_case(ctx, tmp_path / "off")
    assert "vectorSemiImplicitSource" not in (out / "openfoam" / "system" / "fvOptions").read_text()
    raw["geometry"]["parts"][-1]["fan"]["speed_fraction"] = 0.5
    ctx = prepare_case(CaseConfig.from_mapping(raw, tmp_path))
    (fz,) = ctx.fans
    assert fz.curve is not None
    # the straight line through (0, 250), (0.1, 170), (0.2, 90): 250 - 800 Q at full speed; at half speed 62.5 - 400 Q
    assert fz.curve.pressure_rise_pa(0.1) == pytest.approx(0.25 * 250 - 0.5 * 800 * 0.1, rel=1e-9)
    fvo = (write_case(ctx, tmp_path / "on") / "openfoam" / "system" / "fvOptions").read_text()
    assert "vectorSemiImplicitSource" in fvo and "fan_l_curve" in fvo


def test_fan_speed_is_a_sweep_variable(tmp_path: Path) -> None:
    from cfdsetup.sweep import SweepSpec

    base = _raw(tmp_path)
    base["geometry"]["parts"].append(_fan_part(tmp_path))
    s = SweepSpec.from_mapping({"name": "t", "base": base, "points": {"grid": {"fan_speed_fraction": [0.0, 1.0]}},
                                "straight_reference": False}, tmp_path)
    assert [p.name for p in s.points] == ["c_fan0", "c_fan1"]
    speeds = []
    for p in s.points:
        raw = s.point_case(p)
        (fan,) = [q for q in raw["geometry"]["parts"] if q["role"] == "fan"]
        speeds.append(fan["fan"]["speed_fraction"])
    assert speeds == [0.0, 1.0]
    del base["geometry"]["parts"][-1]
    s = SweepSpec.from_mapping({"name": "t", "base": base, "points": {"grid": {"fan_speed_fraction": [1.0]}},
                                "straight_reference": False}, tmp_path)
    with pytest.raises(ConfigError, match="no part with role: fan"):
        s.point_case(s.points[0])


def test_level_references_take_each_corners_fan_speed(tmp_path: Path) -> None:
    # a corner with the fan off is compared with the straight line with the fan off: a level reference shared by the
    # base fan speed would put the fan's effect on the cooling flow and drag into the "curvature" delta
    import csv

    from cfdsetup.sweep import SweepSpec, build_sweep

    base = _raw(tmp_path)
    base["geometry"]["parts"].append(_fan_part(tmp_path))
    s = SweepSpec.from_mapping({"name": "t", "base": base, "points": {"grid": {"fan_speed_fraction": [0.0, 1.0]}},
                                "straight_reference": True}, tmp_path)
    rep = build_sweep(s, tmp_path / "sw")
    refs = ("s_v11_hf30_hr30_fan0", "s_v11_hf30_hr30_fan1")  # the team car's 30 mm ride heights
    assert rep.built == ("c_fan0", "c_fan1", *refs) and not rep.skipped
    with open(tmp_path / "sw" / "sweep.csv", newline="") as f:
        r = {x["name"]: x for x in csv.DictReader(f)}
    for corner, ref, frac in (("c_fan0", refs[0], 0.0), ("c_fan1", refs[1], 1.0)):
        assert r[corner]["straight_case"] == ref
        assert float(r[corner]["fan_speed_fraction"]) == float(r[ref]["fan_speed_fraction"]) == frac
        for name in (corner, ref):  # the fan source written (on) or not (off) in both cases alike
            fvo = (tmp_path / "sw" / "cases" / name / "openfoam" / "system" / "fvOptions").read_text()
            assert ("vectorSemiImplicitSource" in fvo) == (frac > 0.0), name
    # a sweep that leaves the fans alone keeps its reference's name (no fan token) and a blank fan column
    s = SweepSpec.from_mapping({"name": "t", "base": base, "points": {"grid": {"speed_m_s": [11.0]}},
                                "straight_reference": True}, tmp_path)
    rep = build_sweep(s, tmp_path / "plain")
    assert rep.built == ("c_v11", "s_v11_hf30_hr30") and not rep.skipped
    with open(tmp_path / "plain" / "sweep.csv", newline="") as f:
        assert [x["fan_speed_fraction"] for x in csv.DictReader(f)] == ["", ""]
