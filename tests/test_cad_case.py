"""The team car end to end: csm case refuses what is wrong (one line, exit 2, nothing written), repairs on
request, and writes spin origins at the CAD wheel centres, clearances, repairs, summary.txt; csm results."""

from __future__ import annotations

import json
import re
from pathlib import Path

import javalang
import numpy as np
import pytest
import yaml

from cfdsetup.case import prepare_case, write_case
from cfdsetup.config import CaseConfig
from vehdyn.cli import main as csm
from vehdyn.constants import GRAVITY_M_S2

from .cad_car import CAD_ORIGIN_M, RADIUS_M, RIDE_HEIGHT_M, TRACK_M, WHEELBASE_M, team_case
from .conftest import CASES
from .test_starccm import _coordinate_systems

#: design-frame wheel centres of the team car, from its construction (tests/cad_car.py)
CENTRES = {"wheel_fl": (0.0, TRACK_M / 2, RADIUS_M), "wheel_fr": (0.0, -TRACK_M / 2, RADIUS_M),
           "wheel_rl": (-WHEELBASE_M, TRACK_M / 2, RADIUS_M), "wheel_rr": (-WHEELBASE_M, -TRACK_M / 2, RADIUS_M)}


def _yaml(tmp_path: Path, **kw) -> Path:
    raw = team_case(tmp_path, **kw)
    raw["vehicle"] = str(CASES / "vehicles" / "ets_table1.yaml")
    p = tmp_path / "team.yaml"
    p.write_text(yaml.safe_dump(raw), encoding="utf-8")
    return p


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("team")
    raw = team_case(tmp, repair=True)
    raw["mesh"] = {"preset": "coarse", "parts": {"front_wing": {"level": [4, 5]}}}
    cfg = CaseConfig.from_mapping(raw, CASES.resolve())
    ctx = prepare_case(cfg)
    out = write_case(ctx, tmp / "case", previews=True)
    return ctx, out


def _lab(man: dict, name: str, p) -> np.ndarray:
    m = np.array(man["parts"][name]["matrix"])
    return m[:3, :3] @ np.asarray(p) + m[:3, 3]


def test_spin_origins_at_the_cad_wheel_centres_openfoam_and_star(written) -> None:
    ctx, out = written
    man = json.loads((out / "manifest.json").read_text())
    u = (out / "openfoam" / "0.orig" / "Urel").read_text()
    cs = _coordinate_systems(javalang.parse.parse(next((out / "starccm").glob("*.java")).read_text()))
    for name, c in CENTRES.items():
        ref = _lab(man, name, c)
        blk = re.search(name + r"\s*\{[^}]*?type\s+rotatingWallVelocity;[^}]*?origin\s+\(([^)]*)\);[^}]*?axis\s+\(([^)]*)\)", u)
        assert blk, name
        origin = np.array([float(x) for x in blk.group(1).split()])
        # 1 mm: the criterion; the CAD is float32 mm (~1e-4 mm), so this holds with a wide margin
        assert np.abs(origin - ref).max() < 1e-3, (name, origin, ref)
        role = man["wheels"][name]["role"]
        assert np.abs(np.array(cs[f"Axle_{role[-2:]}"]["origin"]) - ref).max() < 1e-3
        axis = np.array([float(x) for x in blk.group(2).split()])
        np.testing.assert_allclose(axis, _lab(man, name, (0.0, 1.0, 0.0)) - _lab(man, name, (0.0, 0.0, 0.0)), atol=1e-9)


def test_manifest_and_summary_list_repairs_clearances_and_levels(written) -> None:
    ctx, out = written
    man = json.loads((out / "manifest.json").read_text())
    rep = {r["part"]: r["actions"] for r in man["cad"]["repairs"]}
    assert set(rep) == {"front_wing", "nose"}
    assert man["cad"]["frame"] == {"source": "declared", "origin_m": list(CAD_ORIGIN_M), "forward": "-x"}
    assert man["cad"]["design_ride_height_m"]["source"] == ["measured", "measured"]
    assert man["cad"]["design_ride_height_m"]["front"] == pytest.approx(RIDE_HEIGHT_M, abs=1e-6)
    cl = man["clearances"]
    assert set(cl) == {p.name for p in ctx.parts}
    # the floor is posed at its own design ride height (30 mm) and rolled: its lowest edge is below 30 mm,
    # by about half its width times the roll angle
    roll = float(ctx.steady["roll_rad"])
    assert cl["floor"]["clearance_m"] == pytest.approx(RIDE_HEIGHT_M - 0.35 * np.sin(abs(roll)), abs=2e-4)
    assert cl["floor"]["warning"] is not None  # 30 mm under 50 mm coarse cells: fewer than 4 cells
    assert man["mesh_levels"]["front_wing"] == [4, 5]
    snappy = (out / "openfoam" / "system" / "snappyHexMeshDict").read_text()
    assert re.search(r"front_wing\s*\{\s*level \(4 5\);", snappy)
    java = next((out / "starccm").glob("*.java")).read_text()
    # STAR: target size at the coarsest level (100 % / 2^4 of the base size), minimum a quarter of the finest (2^5)
    assert 'surfaceControl(mesh, "front_wing", 6.25, 0.78125, ' in java
    assert 'surfaceControl(mesh, "nose", 6.25, 1.5625, ' in java  # aero level 4 both ways: unchanged sizes
    text = (out / "summary.txt").read_text()
    for needle in ("Repairs", "front_wing: removed 1 zero-thickness sheet(s)", "nose: filled 1 hole(s)",
                   "Ground clearance after posing", "floor", "WARNING", "design ride height front/rear 30.0/30.0 mm "
                   "(measured/measured)", "front_wing       level 4-5", "estimated cells", "csm results"):
        assert needle in text, needle
    assert "summary.txt" in man["files"]


def test_wheels_sunk_into_the_ground(written) -> None:
    ctx, _out = written
    for p in ctx.parts:
        if p.role.startswith("wheel"):
            assert float(p.mesh.vertices[:, 2].min()) == pytest.approx(-ctx.cfg.geometry.wheel_sink_m, abs=1e-4)


def test_cli_refuses_each_wrong_input_in_one_line(tmp_path, capsys) -> None:
    cases = [
        ({}, [], r"these parts are not closed.*\(front_wing, nose\)"),
        ({"frame": {"origin_m": list(CAD_ORIGIN_M), "forward": "+x"}}, ["--repair"], r"^csm: error: geometry\.frame\.forward"),
        ({"frame": {"origin_m": [0.0, 0.0, -0.2], "forward": "-x"}}, ["--repair"], r"^csm: error: geometry\.frame\.origin_m"),
        ({"design_ride_height_front_m": 0.04}, ["--repair"], r"^csm: error: geometry\.design_ride_height_front_m = 0\.04"),
        ({}, ["--repair", "--iterations", "0"], r"^csm: error: openfoam\.iterations = 0"),
        ({}, ["--repair", "--radius-m", "-2"], r"^csm: error: operating_point\.radius_m = -2"),
        ({}, ["--repair", "--ride-height-rear-m", "0.4"], r"^csm: error: geometry\.ride_height_rear_m = 0\.4"),
        ({"mesh_parts_bad": True}, ["--repair"], r"^csm: error: mesh\.parts\.no_such_part: no such part"),
    ]
    for i, (geo, args, pat) in enumerate(cases):
        sub = tmp_path / f"c{i}"
        if geo.pop("mesh_parts_bad", False):
            p = _yaml(sub, **geo)
            raw = yaml.safe_load(p.read_text())
            raw["mesh"]["parts"] = {"no_such_part": {"level": 5}}
            p.write_text(yaml.safe_dump(raw))
        else:
            p = _yaml(sub, **geo)
        out = sub / "out"
        rc = csm(["case", str(p), "-o", str(out), "--no-preview", *args])
        err = capsys.readouterr().err.strip()
        assert rc == 2, (args, err)
        assert len(err.splitlines()) == 1 and re.search(pat, err), err
        assert not out.exists()


def test_cli_repair_and_overrides(tmp_path, capsys) -> None:
    p = _yaml(tmp_path)
    out = tmp_path / "out"
    rc = csm(["case", str(p), "-o", str(out), "--no-preview", "--repair", "--radius-m", "20", "--speed-m-s", "12",
              "--direction", "right", "--ride-height-front-m", "0.032", "--ride-height-rear-m", "0.036"])
    o = capsys.readouterr().out
    assert rc == 0
    assert "repaired nose: filled 1 hole(s)" in o and "ground clearance: floor" in o
    man = json.loads((out / "manifest.json").read_text())
    assert man["radius_m"] == 20.0 and man["speed_m_s"] == 12.0 and man["omega_z_rad_s"] == pytest.approx(-12.0 / 20.0)
    assert man["ride_height_m"] == {"front": 0.032, "rear": 0.036}
    # --lateral-accel-g replaces the YAML's speed_m_s: V = sqrt(a R)
    out2 = tmp_path / "out2"
    assert csm(["case", str(p), "-o", str(out2), "--no-preview", "--repair", "--lateral-accel-g", "1.0"]) == 0
    man2 = json.loads((out2 / "manifest.json").read_text())
    assert man2["speed_m_s"] == pytest.approx((GRAVITY_M_S2 * 8.125) ** 0.5, rel=1e-9)
    # --iterations keeps intermediate writes (the schema's default interval: min(100, iterations // 2));
    # until session 5 it set writeInterval = endTime, so a killed --iterations run left no field
    out3 = tmp_path / "out3"
    assert csm(["case", str(p), "-o", str(out3), "--no-preview", "--repair", "--iterations", "300"]) == 0
    cd = (out3 / "openfoam" / "system" / "controlDict").read_text()
    assert re.search(r"^endTime\s+300;", cd, re.M) and re.search(r"^writeInterval\s+100;", cd, re.M), cd[:800]


def _fake_forces(of: Path, name: str, f: tuple[float, float, float], m: tuple[float, float, float], n: int = 200) -> None:
    # 200 iterations: the convergence verdict (results.summarize) needs at least 150
    d = of / "postProcessing" / name / "0"
    d.mkdir(parents=True)
    rows = "".join(f"{i} {f[0]} {f[1]} {f[2]}\n" for i in range(1, n + 1))
    (d / "force.dat").write_text("# Time total_x total_y total_z\n" + rows)
    rows = "".join(f"{i} {m[0]} {m[1]} {m[2]}\n" for i in range(1, n + 1))
    (d / "moment.dat").write_text("# Time total_x total_y total_z\n" + rows)


def test_csm_results_per_part(written, tmp_path, capsys) -> None:
    import shutil

    _ctx, out = written
    case = tmp_path / "case"
    shutil.copytree(out, case)
    man = json.loads((case / "manifest.json").read_text())
    q = man["reference"]["dynamic_pressure_pa"]
    tang = np.array(man["reference"]["path_tangent"])
    # constant forces: the wing 300 N down and 40 N of drag, the floor 200 N down; the car is their sum
    wing = -40.0 * tang + np.array([0.0, 0.0, -300.0])
    floor = np.array([0.0, 0.0, -200.0])
    _fake_forces(case / "openfoam", "forces_car", tuple(wing + floor), (0.0, 0.0, 0.0))
    _fake_forces(case / "openfoam", "forces_front_wing", tuple(wing), (0.0, 0.0, 0.0))
    _fake_forces(case / "openfoam", "forces_floor", tuple(floor), (0.0, 0.0, 0.0))
    assert csm(["results", str(case), "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["total"]["converged"] is True
    assert res["total"]["cla_m2"] == pytest.approx(500.0 / q, rel=1e-12)
    assert res["parts"]["front_wing"]["cla_m2"] == pytest.approx(300.0 / q, rel=1e-12)
    assert res["parts"]["front_wing"]["cda_m2"] == pytest.approx(40.0 / q, rel=1e-12)
    assert res["parts"]["floor"]["cda_m2"] == pytest.approx(0.0, abs=1e-12)
    assert set(res["parts"]) == {"front_wing", "floor"}  # parts without output are left out
    assert csm(["results", str(case / "openfoam")]) == 0  # the openfoam/ subfolder works too
    table = capsys.readouterr().out
    assert "converged after 200 iterations" in table and re.search(r"front_wing\s+" + f"{300.0 / q:.4g}", table)
    uncs = re.search(r"iteration uncertainty of the means: CLA ±(\S+), CDA ±(\S+), CSA ±(\S+), balance ±(\S+)", table)
    assert uncs and all(abs(float(u)) < 1e-12 for u in uncs.groups()) and "verdict:" not in table  # constant: round-off
    # an oscillating run (+-5 % on the wing's downforce, no drift): not converged but statistically steady, the
    # uncertainty is the half range and the reasons are printed; a mesh report is shown when there is one
    shutil.rmtree(case / "openfoam" / "postProcessing")
    it = np.arange(1, 401)
    for name, base in (("forces_car", wing + floor), ("forces_front_wing", wing)):
        d = case / "openfoam" / "postProcessing" / name / "0"
        d.mkdir(parents=True)
        fz = base[2] + 0.05 * 300.0 * np.sin(0.3 * it)
        (d / "force.dat").write_text("# Time total_x total_y total_z\n" + "".join(
            f"{i} {base[0]} {base[1]} {z}\n" for i, z in zip(it, fz, strict=True)))
        (d / "moment.dat").write_text("# Time total_x total_y total_z\n" + "".join(f"{i} 0 0 0\n" for i in it))
    (case / "openfoam" / "csm_mesh_report.json").write_text(json.dumps(
        {"layer_coverage_pct": 91.25, "checkmesh_ok": True, "layer_quality": "strict"}))
    assert csm(["results", str(case)]) == 0
    table = capsys.readouterr().out
    assert "NOT converged (statistically steady) after 400 iterations" in table
    assert "verdict: not converged, but statistically steady" in table and "cla_m2 leaves the ±2 % band" in table
    assert f"the tail mean is usable; more iterations narrow its uncertainty: (cd {case / 'openfoam'} && ./Allrun NP " \
           "continue 900)" in table
    unc = float(re.search(r"CLA ±([0-9.eE+-]+)", table).group(1))
    assert unc == pytest.approx(15.0 / q, rel=0.012)  # half range of the 15 N swing (sampled peaks: 1.1 %)
    assert "prism layers on 91.2 % of the wall faces, checkMesh OK, layer quality strict" in table
    assert csm(["results", str(tmp_path)]) == 2
    assert "no manifest.json" in capsys.readouterr().err
