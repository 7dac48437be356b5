"""Near-wall sizing, inlet turbulence, domain lengths under the angle cap, ground-gap boxes, the mesh report."""

from __future__ import annotations

import json
import logging
import math
import subprocess
import sys

import numpy as np
import pytest

from cfdsetup.config import DomainSpec
from cfdsetup.domain import block_mesh_layout, build_sector, ground_gap_boxes
from cfdsetup.numerics import MAX_LAYERS, flat_plate_cf, inlet_turbulence, layer_count, layer_sizing
from cfdsetup.render import render
from vehdyn.errors import ConfigError

NU = 1.5e-5


def test_flat_plate_cf_schlichting_values() -> None:
    # the formula itself, and against an independent correlation: White's c_f = 0.455 / ln^2(0.06 Re)
    # (Viscous Fluid Flow, eq. 6-121); the two fits agree within ~2 % over 1e6..1e8
    assert flat_plate_cf(1e6) == pytest.approx(11.35**-2.3, rel=1e-12)
    for re in (1e6, 3e6, 1e7, 1e8):
        assert flat_plate_cf(re) == pytest.approx(0.455 / math.log(0.06 * re) ** 2, rel=0.02), re
    with pytest.raises(ConfigError, match="Reynolds"):
        flat_plate_cf(10.0)


def test_layer_sizing_puts_the_first_centre_at_the_target() -> None:
    s = layer_sizing(11.0, 2.9, NU, 3, 1.2, yplus_target=40.0)
    # back-substitution: the first cell centre (half the first layer) at y+ = 40 for the same u_tau
    assert 0.5 * s.first_m * s.friction_velocity_m_s / NU == pytest.approx(40.0, rel=1e-12)
    assert s.total_m == pytest.approx(s.first_m * (1 + 1.2 + 1.44), rel=1e-12)
    assert s.final_m == pytest.approx(s.first_m * 1.44, rel=1e-12)
    # order of magnitude for an FSAE car at skidpad speed: u_tau ~ 0.44 m/s, first layer ~ 2.7 mm
    assert 0.4 < s.friction_velocity_m_s < 0.5 and 2.0e-3 < s.first_m < 3.5e-3
    # faster -> thinner (u_tau grows with V)
    assert layer_sizing(20.0, 2.9, NU, 3).first_m < s.first_m
    assert layer_sizing(11.0, 2.9, NU, 0).total_m == 0.0


def test_layer_count_brings_the_last_layer_to_the_fraction_of_the_cell() -> None:
    # a 2.5 mm first layer, ratio 1.25, 50 mm cell, fraction 0.3 -> last layer wanted 15 mm:
    # 2.5 * 1.25^(n-1) = 15 -> n - 1 = ln 6 / ln 1.25 = 8.03 -> n = 9 (last layer 14.9 mm)
    n = layer_count(2.5e-3, 1.25, 0.05, 0.3, 2)
    assert n == 9
    assert 2.5e-3 * 1.25 ** (n - 1) == pytest.approx(0.3 * 0.05, rel=0.13)  # within half a ratio step
    # the least count wins on a fine cell, the cap on a huge one, and no layers stays no layers
    assert layer_count(2.5e-3, 1.25, 0.005, 0.3, 3) == 3
    assert layer_count(1e-5, 1.25, 1.0, 0.3, 2) == MAX_LAYERS
    assert layer_count(2.5e-3, 1.25, 0.05, 0.3, 0) == 0
    # halving the cell removes ln 2 / ln 1.25 = 3.1 layers
    assert layer_count(2.5e-3, 1.25, 0.05, 0.3, 1) - layer_count(2.5e-3, 1.25, 0.025, 0.3, 1) == 3
    with pytest.raises(ConfigError, match="layer count"):
        layer_count(0.0, 1.25, 0.05, 0.3, 2)


def test_inlet_turbulence_from_intensity_and_viscosity_ratio() -> None:
    k, om = inlet_turbulence(11.0, 0.01, 10.0, NU)
    assert k == pytest.approx(1.5 * 0.11**2, rel=1e-12)
    assert k / om / NU == pytest.approx(10.0, rel=1e-12)  # nu_t / nu = k / (omega nu)


def test_upstream_length_is_honoured_under_the_cap() -> None:
    spec = DomainSpec()  # 3 car lengths up, 8 down, 240 deg cap
    L, front, rear = 3.0, 1.1, 1.9
    s = build_sector(spec, 8.125, 1, L, front_m=front, rear_m=rear)
    assert s.length_up_m == pytest.approx(3 * L + front, rel=1e-12)  # from the nose, as asked
    assert s.span_deg == pytest.approx(240.0, rel=1e-12)
    assert s.capped == "downstream"
    # a tighter cap that cannot even hold the upstream length: cut and reported
    tight = DomainSpec(max_angle_deg=60.0)
    # a handler on the module's own logger: a CLI test earlier in the run sets propagate=False on
    # "cfdsetup" (csm's one-line stderr handler), so the root logger (caplog) may not see the record
    seen: list[logging.LogRecord] = []
    h = logging.Handler(logging.WARNING)
    h.emit = seen.append  # type: ignore[method-assign]
    lg = logging.getLogger("cfdsetup.domain")
    lg.addHandler(h)
    try:
        t = build_sector(tight, 8.125, 1, L, front_m=front, rear_m=rear)
    finally:
        lg.removeHandler(h)
    assert t.capped == "upstream" and any("upstream" in r.getMessage() for r in seen)
    assert t.length_down_m == pytest.approx(rear + L, rel=1e-9)  # the tail plus one car length kept
    # a large radius: nothing capped, lengths as asked
    big = build_sector(spec, 1000.0, 1, L, front_m=front, rear_m=rear)
    assert big.capped == "" and big.length_down_m == pytest.approx(8 * L + rear, rel=1e-12)


def test_straight_twin_takes_its_turns_lengths() -> None:
    spec = DomainSpec()
    turn = build_sector(spec, 8.125, 1, 3.0, front_m=1.1, rear_m=1.9)
    twin = build_sector(spec, 0.0, 1, 3.0, straight=True, front_m=1.1, rear_m=1.9, twin_radius_m=8.125)
    assert (twin.length_up_m, twin.length_down_m) == (turn.length_up_m, turn.length_down_m)
    assert twin.half_width_m == turn.half_width_m and twin.height_m == turn.height_m


@pytest.mark.parametrize("straight", [False, True])
def test_grid_offset_moves_the_background_grid_only(straight) -> None:
    # half a cell along and across the path: same cell counts (same cell size), vertices shifted
    spec, cell = DomainSpec(), 0.4
    kw = dict(straight=straight, front_m=1.1, rear_m=1.9)
    a = build_sector(spec, 250.0, 1, 3.0, **kw)
    b = build_sector(spec, 250.0, 1, 3.0, grid_offset_m=0.5 * cell, **kw)
    la, lb = block_mesh_layout(a, cell), block_mesh_layout(b, cell)
    assert [blk[1] for blk in la["blocks"]] == [blk[1] for blk in lb["blocks"]]  # type: ignore[index]
    va, vb = np.array(la["vertices"]), np.array(lb["vertices"])
    if straight:
        assert np.allclose(vb - va, [0.2, 0.2, 0.0], atol=1e-12)
    else:
        ra, rb = np.hypot(va[:, 0], va[:, 1]), np.hypot(vb[:, 0], vb[:, 1])
        assert np.allclose(rb - ra, 0.2, atol=1e-9)  # radially
        dth = np.arctan2(vb[:, 1], vb[:, 0]) - np.arctan2(va[:, 1], va[:, 0])
        assert np.allclose(dth * 250.0, 0.2, atol=1e-9)  # along the path, arc length at R
    # the car (around the reference point) stays inside
    assert b.contains(np.array([[250.0 if not straight else 0.0, 0.0, 0.5]])).all()


def test_ground_gap_box_meets_the_stated_cells() -> None:
    # a front wing 30 mm above the ground: with a 0.32 m background and 3 cells wanted, the level is
    # the smallest l with 0.030 / (0.32 / 2^l) >= 3 -> 2^l >= 32 -> l = 5 (10 mm, exactly 3 cells)
    wing = np.array([[-0.3, 1.0, 0.030], [0.3, 1.0, 0.030], [-0.3, 1.5, 0.05], [0.3, 1.5, 0.09], [0.0, 1.2, 0.2]])
    high = wing + np.array([0.0, 0.0, 0.9])
    boxes = ground_gap_boxes([("front_wing", "aero", wing), ("rear_wing", "aero", high), ("w", "wheel_FL", wing),
                              ("undertray", "body", wing)], 0.32, 3)
    assert [b.part for b in boxes] == ["front_wing"]
    g = boxes[0]
    assert g.level == 5 and g.cells_in_gap >= 3.0 - 1e-9 and g.cell_m == pytest.approx(0.01)
    assert g.box["max"][2] == pytest.approx(0.030) and g.box["min"][2] < 0.0  # type: ignore[index]
    # the footprint is the low part only (z <= 2 gap), padded by one gap
    assert g.box["max"][1] == pytest.approx(1.5 + 0.03)  # type: ignore[index]
    assert ground_gap_boxes([("front_wing", "aero", wing)], 0.32, 0) == []
    # the undertray (role body) gets a box at a fixed level, whatever its gap: level 4 on a 0.4 m
    # background is 25 mm, so a 30 mm floor has 1.2 cells, and a higher (unrolled) floor the same level
    ub = ground_gap_boxes([("undertray", "body", wing)], 0.4, 3, body_level=4)
    assert [(b.part, b.level) for b in ub] == [("undertray", 4)] and ub[0].cells_in_gap == pytest.approx(1.2)
    up = ground_gap_boxes([("undertray", "body", wing + np.array([0.0, 0.0, 0.01]))], 0.4, 3, body_level=4)
    assert up[0].level == 4 and up[0].cells_in_gap == pytest.approx(1.6)
    assert ground_gap_boxes([("undertray", "body", wing)], 0.4, 3) == []  # level 0: no box
    capped = ground_gap_boxes([("fw", "aero", wing * np.array([1, 1, 0.01]))], 0.32, 3, max_level=6)
    assert capped[0].level == 6 and capped[0].cells_in_gap < 3.0  # the cap says what it gives


SNAPPY_LOG = """
Layer addition iteration 0
Detected 12 illegal faces (concave, zero area or negative cell pyramid volume)
Extruding 7000 out of 8298 faces (84.36%). Removed extrusion at 300 faces.
Added 20000 out of 24894 cells (80.3%).
Layer addition iteration 1
Extruding 6900 out of 8298 faces (83.15%). Removed extrusion at 10 faces.
Added 19990 out of 24894 cells (80.3%).

patch      faces    layers   overall thickness
                             [m]       [%]
-----      -----    ------   ---       ---
body       2137     2.6      0.0091    88.1
front_wing 2211     2.9      0.0098    95.2

Layer mesh : cells:102345  faces:300000  points:120000
"""
CHECK_OK = "    cells:            102345\n    Max skewness = 2.5 OK.\n\nMesh OK.\n"
CHECK_BAD = ("    cells:            78265\n ***Max skewness = 4.158942947, 1 highly skew faces detected which may "
             "impair the quality of the results\n\nFailed 1 mesh checks.\n")


@pytest.mark.parametrize("log, check, cov, ok, nwarn", [
    (SNAPPY_LOG, CHECK_OK, 100 * 6900 / 8298, True, 0),
    (SNAPPY_LOG.replace("6900 out of", "5000 out of"), CHECK_BAD, 100 * 5000 / 8298, False, 2),
    ("", "", None, None, 1),  # no logs: the layer stage did not run
])
def test_mesh_report_parses_snappy_and_checkmesh(tmp_path, log, check, cov, ok, nwarn) -> None:
    script = render("openfoam", "csm_mesh_report.py.j2", csm_version="test", min_coverage_pct=80.0,
                    params_json=json.dumps({"layers": 3, "min_coverage_pct": 80.0, "ground_gap": {}}))
    (tmp_path / "r.py").write_text(script)
    if log:
        (tmp_path / "log.snappyHexMesh").write_text(log)
    if check:
        (tmp_path / "log.checkMesh").write_text(check)
    r = subprocess.run([sys.executable, "r.py"], cwd=tmp_path, capture_output=True, text=True, check=True)
    rep = json.loads((tmp_path / "csm_mesh_report.json").read_text())
    assert len(rep["warnings"]) == nwarn, rep["warnings"]
    if cov is None:
        assert "layer_coverage_pct" not in rep and "no layer statistics" in r.stderr
        return
    assert rep["layer_coverage_pct"] == pytest.approx(cov, rel=1e-12)  # the LAST extrusion line counts
    assert rep["checkmesh_ok"] is ok
    assert rep["layer_table"]["front_wing"] == {"faces": 2211, "layers": 2.9, "thickness_m": 0.0098, "thickness_pct": 95.2}
    if nwarn:
        assert "WARNING: prism layers cover only 60.3 %" in r.stderr and "skewness" in r.stderr
    assert math.isfinite(rep["layer_coverage_pct"])


@pytest.mark.parametrize("direction, centre_x", [("left", -1.0), ("right", 1.0)])
def test_straight_twin_shares_the_turns_sign_and_lengths(direction, centre_x) -> None:
    # issue 14: the twin's "toward the centre" is the side its turn's centre is on (the car's left for a
    # left turn: -x with the car heading +y), and the twin's tunnel has the turn's arc lengths
    import copy
    from pathlib import Path

    import yaml

    from cfdsetup.case import prepare_case
    from cfdsetup.config import CaseConfig

    cases = Path(__file__).resolve().parent.parent / "cases"
    raw = yaml.safe_load((cases / "skidpad.yaml").read_text())
    raw.update({"mesh": {"preset": "coarse"}, "solvers": ["openfoam"]})
    raw["operating_point"] = dict(raw["operating_point"], direction=direction)
    turn = prepare_case(CaseConfig.from_mapping(raw, cases))
    twin_raw = copy.deepcopy(raw) | {"straight": True}
    twin = prepare_case(CaseConfig.from_mapping(twin_raw, cases))
    assert twin.pose.to_centre == (centre_x, 0.0, 0.0)
    assert twin.sector.length_up_m == pytest.approx(turn.sector.length_up_m, rel=1e-12)
    assert twin.sector.length_down_m == pytest.approx(turn.sector.length_down_m, rel=1e-12)
    # a side force toward the centre reads positive in both (results.coefficients' turn sense)
    head = np.array(twin.pose.heading)
    assert float(np.cross(head, twin.pose.to_centre)[2]) * (1 if direction == "left" else -1) > 0
    # and the turn's ground-gap refinement: the rolled turn's front wing is 22.9 mm up (level 6 at coarse for
    # 2 cells), the twin's 35 mm (level 5 on its own); the twin's box keeps its own height but the turn's level
    tg = {g.part: g for g in turn.ground_gaps}
    wg = {g.part: g for g in twin.ground_gaps}
    assert tg["front_wing"].level == 6 and wg["front_wing"].gap_m > tg["front_wing"].gap_m + 0.01
    assert {p: g.level for p, g in wg.items()} == {p: g.level for p, g in tg.items()}
    assert twin.boxes[-1]["name"] == "box_gap_front_wing" and twin.boxes[-1]["level"] == 6


def test_clearance_counts_the_ground_gap_box_cells() -> None:
    # the front wing's gap gets its ground-gap box (coarse: 2 cells wanted, 0.4 m background -> level 6,
    # 6.25 mm), so the clearance check counts those cells, not the 25 mm surface cells; the undertray's
    # box (coarse: level 4, 25 mm) replaces its 50 mm surface cells
    import yaml

    from cfdsetup.case import prepare_case
    from cfdsetup.config import CaseConfig

    from .conftest import CASES

    raw = yaml.safe_load((CASES / "skidpad.yaml").read_text()) | {"mesh": {"preset": "coarse"}}
    ctx = prepare_case(CaseConfig.from_mapping(raw, CASES.resolve()))
    cl = {c.part: c for c in ctx.clearances}
    fw, body = cl["front_wing"], cl["body"]
    assert fw.cell_m == pytest.approx(0.4 / 2**6) and "ground-gap box (level 6)" in (fw.warning or fw.cell_source)
    assert fw.cells == pytest.approx(fw.clearance_m / 0.00625)
    assert body.cell_m == pytest.approx(0.4 / 2**4) and body.cell_source == "its ground-gap box (level 4)"
    assert body.warning is not None and "raise mesh.underbody_gap_level" in body.warning  # 0.95 cells < 4
    # without the box the body's own surface level counts
    raw["mesh"] = {"preset": "coarse", "underbody_gap_level": 0}
    bare = {c.part: c for c in prepare_case(CaseConfig.from_mapping(raw, CASES.resolve())).clearances}["body"]
    assert bare.cell_m == pytest.approx(0.4 / 2**3) and "refine the part" in (bare.warning or "")


def test_mesh_presets_form_a_refining_family() -> None:
    # the validation mesh study (Celik et al. 2008) needs distinct, successively finer levels with a
    # refinement ratio above 1.3 between neighbours; medium was a copy of default until 2026-12-15
    from cfdsetup.config import MESH_PRESETS

    order = ("coarse", "medium", "default", "fine")
    for key in ("body_level", "aero_level", "wheel_level"):
        h = [MESH_PRESETS[p]["background_cell_m"] / 2 ** MESH_PRESETS[p][key] for p in order]
        ratios = [a / b for a, b in zip(h[:-1], h[1:], strict=True)]
        assert all(r > 1.3 for r in ratios), (key, ratios)
    bg = [MESH_PRESETS[p]["background_cell_m"] / 2 ** MESH_PRESETS[p]["near_level"] for p in order]
    assert bg == sorted(bg, reverse=True) and len(set(bg)) == 4



@pytest.mark.parametrize("preset", ["coarse", "medium", "default", "fine"])
def test_no_preset_asks_for_a_stack_whose_last_layer_swamps_the_surface_cell(preset) -> None:
    # the per-part count (numerics.layer_count) aims the outermost layer at 0.3 of the part's surface cell;
    # the preset's minimum count must not override that into a stack whose last layer is more than half a
    # cell (fine asked for 5 layers, last 6.6 mm over 3.9 mm cells, until 2026-12-15). A single layer is
    # exempt: its thickness is the y+ 40 first layer, fixed by the flow.
    import yaml

    from cfdsetup.case import prepare_case
    from cfdsetup.config import CaseConfig
    from cfdsetup.numerics import case_part_layers

    from .conftest import CASES

    raw = yaml.safe_load((CASES / "skidpad.yaml").read_text()) | {"mesh": {"preset": preset}}
    ctx = prepare_case(CaseConfig.from_mapping(raw, CASES.resolve()))
    levels = {p.name: p.level for p in ctx.parts}
    for name, ls in case_part_layers(ctx).items():
        cell = ctx.cfg.mesh.background_cell_m / 2 ** levels[name]
        assert ls.n_layers == 1 or ls.final_m <= 0.5 * cell, (preset, name, ls.n_layers, ls.final_m, cell)

CHECK_INVERTED = ("    cells:            194217\n ***Error in face pyramids: 6 faces are incorrectly oriented.\n\n"
                  "Failed 1 mesh checks.\n")


def _fake_openfoam(bin_dir, first_check: str) -> None:
    """blockMesh/surfaceFeatureExtract/snappyHexMesh/checkMesh stand-ins that record their calls."""
    bin_dir.mkdir()
    rec = 'echo "$(basename "$0") $*" >> "$CSM_FAKE_CALLS"\n'
    for name in ("blockMesh", "surfaceFeatureExtract"):
        (bin_dir / name).write_text("#!/bin/sh\n" + rec + "mkdir -p constant/polyMesh\n")
    (bin_dir / "snappyHexMesh").write_text("#!/bin/sh\n" + rec + f"cat <<'X'\n{SNAPPY_LOG}X\n")
    # the first checkMesh answers first_check, later ones a clean mesh
    (bin_dir / "checkMesh").write_text(
        "#!/bin/sh\n" + rec + 'if [ -f "$CSM_FAKE_CALLS.checked" ]; then cat <<\'X\'\n' + CHECK_OK + "X\nexit 0\nfi\n"
        'touch "$CSM_FAKE_CALLS.checked"\ncat <<\'X\'\n' + first_check + "X\n"
        + ("exit 1\n" if "Failed" in first_check else "exit 0\n"))
    for f in bin_dir.iterdir():
        f.chmod(0o755)


@pytest.fixture(scope="module")
def demo_openfoam_case(tmp_path_factory):
    """The demo car's coarse skidpad, OpenFOAM only, written once for the Allrun tests."""
    import yaml

    from cfdsetup.case import prepare_case, write_case
    from cfdsetup.config import CaseConfig

    from .conftest import CASES

    raw = yaml.safe_load((CASES / "skidpad.yaml").read_text()) | {"mesh": {"preset": "coarse"}, "solvers": ["openfoam"]}
    out = tmp_path_factory.mktemp("allrun") / "case"
    return write_case(prepare_case(CaseConfig.from_mapping(raw, CASES.resolve())), out, previews=False) / "openfoam"


@pytest.mark.parametrize("first_check, retried", [(CHECK_INVERTED, True), (CHECK_BAD, False), (CHECK_OK, False)])
def test_allrun_meshes_again_with_strict_layer_quality_after_inverted_cells(tmp_path, demo_openfoam_case, first_check,
                                                                            retried) -> None:
    # issue 14 on a team car (tests/cad_car.py, coarse): the relaxed layer stage (minTetQuality -1e30) left
    # 6 wrongly oriented face pyramids under the floor and the front wing; Allrun then meshes again with
    # system/snappyHexMeshDict.strict and the report says so. A skewness failure alone is not retried
    # (strict tet quality does not address it); a clean mesh is not meshed twice.
    import os
    import shutil

    of = tmp_path / "openfoam"
    shutil.copytree(demo_openfoam_case, of, symlinks=True)
    relaxed = (of / "system" / "snappyHexMeshDict").read_text()
    strict = (of / "system" / "snappyHexMeshDict.strict").read_text()
    assert "relaxed { maxNonOrtho 75; minTetQuality -1e30; }" in relaxed
    assert "relaxed { maxNonOrtho 75; }" in strict and "-1e30" not in strict.replace("// minTetQuality -1e30", "")
    assert relaxed.replace("-1e30", "") != strict  # otherwise the same dictionary
    _fake_openfoam(tmp_path / "bin", first_check)
    calls = tmp_path / "calls"
    env = dict(os.environ, PATH=f"{tmp_path / 'bin'}:{os.environ['PATH']}", CSM_FAKE_CALLS=str(calls),
               PYTHON=sys.executable, WM_PROJECT_DIR="/nonexistent")
    r = subprocess.run(["./Allrun", "1", "mesh"], cwd=of, env=env, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    snappy_calls = [c for c in calls.read_text().splitlines() if c.startswith("snappyHexMesh")]
    rep = json.loads((of / "csm_mesh_report.json").read_text())
    if retried:
        assert snappy_calls == ["snappyHexMesh -overwrite", "snappyHexMesh -overwrite -dict system/snappyHexMeshDict.strict"]
        assert rep["layer_quality"] == "strict" and rep["checkmesh_ok"] is True
        assert rep["relaxed_pass_failures"] == ["***Error in face pyramids: 6 faces are incorrectly oriented."]
        assert "meshing again with strict layer quality" in r.stderr
        assert (of / "log.checkMesh.relaxed").is_file() and (of / "log.snappyHexMesh.relaxed").is_file()
    else:
        assert snappy_calls == ["snappyHexMesh -overwrite"] and rep["layer_quality"] == "relaxed"
        assert rep["checkmesh_ok"] is (first_check is CHECK_OK)
    # a rerun starts from a clean slate: a stale relaxed log does not make the next report say "strict"
    (of / "log.checkMesh.relaxed").write_text(CHECK_INVERTED)
    calls.unlink()
    (tmp_path / "calls.checked").touch()  # every checkMesh now answers OK
    subprocess.run(["./Allrun", "1", "mesh"], cwd=of, env=env, capture_output=True, text=True, timeout=120, check=True)
    assert json.loads((of / "csm_mesh_report.json").read_text())["layer_quality"] == "relaxed"


def _with_results(of):
    """Give an OpenFOAM case folder a user's solver output: a force history and a decomposed solution."""
    (of / "postProcessing" / "forces_car" / "0").mkdir(parents=True)
    (of / "postProcessing" / "forces_car" / "0" / "force.dat").write_text("# Time total\n300 (1 2 3)\n")
    (of / "processor1" / "300").mkdir(parents=True)
    (of / "processor1" / "300" / "U").write_text("hours of solving\n")
    (of / "processor1" / "0").mkdir()  # decomposed initial fields: not results


def test_allrun_stops_before_deleting_solver_results(tmp_path, demo_openfoam_case) -> None:
    # "solver results a user already has are never deleted by csm": Allrun used to start with
    # rm -rf processor* postProcessing, so running it again on a solved (or timed-out) case lost the run
    import os
    import shutil

    of = tmp_path / "openfoam"
    shutil.copytree(demo_openfoam_case, of, symlinks=True)
    _with_results(of)
    _fake_openfoam(tmp_path / "bin", CHECK_OK)
    calls = tmp_path / "calls"
    env = dict(os.environ, PATH=f"{tmp_path / 'bin'}:{os.environ['PATH']}", CSM_FAKE_CALLS=str(calls),
               PYTHON=sys.executable, WM_PROJECT_DIR="/nonexistent")
    env.pop("CSM_OVERWRITE", None)
    r = subprocess.run(["./Allrun", "1", "mesh"], cwd=of, env=env, capture_output=True, text=True, timeout=120)
    assert r.returncode == 3, r.stderr
    assert "already has solver results: postProcessing processor1/300" in r.stderr, r.stderr
    assert "CSM_OVERWRITE=1 ./Allrun 1 mesh" in r.stderr
    assert not calls.exists()  # nothing ran
    assert (of / "processor1" / "300" / "U").read_text() == "hours of solving\n"
    assert (of / "postProcessing" / "forces_car" / "0" / "force.dat").is_file()
    # asked for explicitly, Allrun replaces them, and starts at 0 again after an earlier "continue"
    cd = of / "system" / "controlDict"
    cd.write_text(cd.read_text().replace("\nstartFrom       startTime;", "\nstartFrom       latestTime;"))
    assert "\nstartFrom       latestTime;" in cd.read_text()
    r = subprocess.run(["./Allrun", "1", "mesh"], cwd=of, env=env | {"CSM_OVERWRITE": "1"}, capture_output=True,
                       text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert "\nstartFrom       startTime;" in cd.read_text()
    assert calls.read_text().splitlines()[0] == "blockMesh "
    assert not (of / "processor1").exists() and not (of / "postProcessing").exists()


def test_run_case_refuses_a_case_with_solver_results(tmp_path, monkeypatch) -> None:
    # csm run / csm sweep run say so before Allrun starts (a sweep marks the case failed with the message)
    import cfdsetup.run as run
    from vehdyn.errors import ConfigError

    of = tmp_path / "openfoam"
    of.mkdir()
    (of / "Allrun").write_text("touch ran\n")
    assert run.solver_results(of) == []
    _with_results(of)
    (of / "1e-05").mkdir()  # a time folder however it is written
    (of / "0.orig").mkdir()
    assert run.solver_results(of) == ["1e-05", "postProcessing", "processor1/300"]
    monkeypatch.delenv("CSM_OVERWRITE", raising=False)
    monkeypatch.setattr(run, "openfoam_available", lambda: True)
    with pytest.raises(ConfigError, match=r"already has solver results \(1e-05, postProcessing, processor1/300\)"):
        run.run_case(of)
    assert not (of / "ran").exists()
    with pytest.raises(ConfigError, match="--end = 900: .* with --continue"):
        run.run_case(of, end_iteration=900)  # an end without carrying on
    # carrying the run on (Allrun NP continue) is not refused; nor is anything with CSM_OVERWRITE=1
    monkeypatch.setattr(run, "openfoam_available", lambda: False)
    with pytest.raises(ConfigError, match="OpenFOAM not found"):
        run.run_case(of, resume=True, end_iteration=900)
    monkeypatch.setenv("CSM_OVERWRITE", "1")
    with pytest.raises(ConfigError, match="OpenFOAM not found"):
        run.run_case(of)


def _continue_env(tmp_path):
    """Stand-ins for decomposePar, mpirun, the solver and reconstructPar that record their calls."""
    import os

    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    for name in ("decomposePar", "mpirun", "SRFSimpleFoam", "reconstructPar", "blockMesh", "snappyHexMesh"):
        (bin_dir / name).write_text('#!/bin/sh\necho "$(basename "$0") $*" >> "$CSM_FAKE_CALLS"\n')
        (bin_dir / name).chmod(0o755)
    calls = tmp_path / "calls"
    env = dict(os.environ, PATH=f"{bin_dir}:{os.environ['PATH']}", CSM_FAKE_CALLS=str(calls), PYTHON=sys.executable,
               WM_PROJECT_DIR="/nonexistent")
    env.pop("CSM_OVERWRITE", None)
    return env, calls


def _solved(tmp_path, demo_openfoam_case, n_proc: int):
    """A copy of the coarse case as a solved run leaves it: mesh, 300 iterations, forces (decomposed if n_proc)."""
    import shutil

    of = tmp_path / "openfoam"
    shutil.copytree(demo_openfoam_case, of, symlinks=True)
    (of / "constant" / "polyMesh").mkdir()
    (of / "constant" / "polyMesh" / "faces").write_text("mesh\n")
    (of / "300").mkdir()
    (of / "300" / "U").write_text("solution\n")
    (of / "postProcessing" / "forces_car" / "0").mkdir(parents=True)
    for i in range(n_proc):
        (of / f"processor{i}" / "300").mkdir(parents=True)
    (of / "csm_done").touch()
    return of


@pytest.mark.parametrize("n_proc, np_arg, expected", [
    (0, "1", ["SRFSimpleFoam "]),
    (2, "1", ["reconstructPar -newTimes", "SRFSimpleFoam "]),  # the decomposed run's iterations first
    (2, "2", ["mpirun -np 2 SRFSimpleFoam -parallel", "reconstructPar -latestTime"]),
    (0, "2", ["decomposePar -latestTime", "mpirun -np 2 SRFSimpleFoam -parallel", "reconstructPar -latestTime"]),
])
def test_allrun_continue_goes_on_from_the_latest_iteration(tmp_path, demo_openfoam_case, n_proc, np_arg,
                                                           expected) -> None:
    # ./Allrun NP continue [END]: a stopped or finished run carries on (to END) on its own mesh; nothing is
    # meshed, initialised or deleted (the manual restart every long validation run needed until now)
    of = _solved(tmp_path, demo_openfoam_case, n_proc)
    env, calls = _continue_env(tmp_path)
    r = subprocess.run(["./Allrun", np_arg, "continue", "1500"], cwd=of, env=env, capture_output=True, text=True,
                       timeout=60)
    assert r.returncode == 0, r.stderr
    assert calls.read_text().splitlines() == expected
    cd = (of / "system" / "controlDict").read_text()
    assert "\nendTime         1500;" in cd and "\nstartFrom       latestTime;" in cd
    assert (of / "300" / "U").read_text() == "solution\n" and (of / "postProcessing" / "forces_car" / "0").is_dir()
    assert (of / "log.SRFSimpleFoam.continue1").is_file() and (of / "csm_done").is_file()
    if np_arg == "2" and n_proc == 0:
        assert "numberOfSubdomains 2;" in (of / "system" / "decomposeParDict").read_text()
    # a second continuation keeps the first one's log and leaves endTime alone without END
    r = subprocess.run(["./Allrun", np_arg, "continue"], cwd=of, env=env, capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    assert (of / "log.SRFSimpleFoam.continue2").is_file() and (of / "log.SRFSimpleFoam.continue1").is_file()
    assert "\nendTime         1500;" in (of / "system" / "controlDict").read_text()


@pytest.mark.parametrize("setup, args, message", [
    ("decomposed for 2", ["4", "continue"], "decomposed for 2 ranks: ./Allrun 2 continue"),
    ("solved", ["1", "continue", "12a"], "END = '12a': must be a whole number of iterations"),
    ("meshed only", ["1", "continue"], "no solution to continue from"),
    ("nothing", ["1", "continue"], "no mesh here"),
])
def test_allrun_continue_says_why_it_cannot(tmp_path, demo_openfoam_case, setup, args, message) -> None:
    import shutil

    if setup == "nothing":
        of = tmp_path / "openfoam"
        shutil.copytree(demo_openfoam_case, of, symlinks=True)
    else:
        of = _solved(tmp_path, demo_openfoam_case, 2 if setup == "decomposed for 2" else 0)
        if setup == "meshed only":
            shutil.rmtree(of / "300")
    before = (of / "system" / "controlDict").read_text()
    env, calls = _continue_env(tmp_path)
    r = subprocess.run(["./Allrun", *args], cwd=of, env=env, capture_output=True, text=True, timeout=60)
    assert r.returncode == 1 and message in r.stderr, r.stderr
    assert not calls.exists()
    assert (of / "system" / "controlDict").read_text() == before


@pytest.mark.parametrize("aero_layers", [False, True])
def test_wings_get_layers_only_when_asked(aero_layers) -> None:
    # mesh.aero_layers: off, aero parts (wings) get no prism layers; on, the same per-part rule as every
    # other wall (a stack from their own surface cell, numerics.layer_count)
    import yaml

    from cfdsetup.case import prepare_case
    from cfdsetup.config import CaseConfig
    from cfdsetup.numerics import case_layers, case_part_layers, layer_count

    from .conftest import CASES

    raw = yaml.safe_load((CASES / "skidpad.yaml").read_text()) | {"mesh": {"preset": "default",
                                                                            "aero_layers": aero_layers}}
    ctx = prepare_case(CaseConfig.from_mapping(raw, CASES.resolve()))
    stacks, base, mesh = case_part_layers(ctx), case_layers(ctx), ctx.cfg.mesh
    for p in ctx.parts:
        if p.role in ("radiator", "fan"):
            continue
        want = layer_count(base.first_m, mesh.layer_expansion, mesh.background_cell_m / 2 ** p.level,
                           mesh.layer_final_thickness, mesh.layers)
        assert want >= 1
        got = stacks[p.name].n_layers
        assert got == (0 if p.role == "aero" and not aero_layers else want), (p.name, p.role, got)
    assert {p.role for p in ctx.parts} >= {"aero", "body"}


@pytest.mark.parametrize(("preset", "layered"), [("coarse", True), ("medium", False), ("default", False), ("fine", False)])
def test_wing_layers_by_preset(preset, layered) -> None:
    # the presets' near-wall choice for wings (docs/validation.md "Session 7"): coarse (CI) layered, the design
    # presets bare; an explicit mesh.aero_layers overrides it either way
    import yaml

    from cfdsetup.config import CaseConfig

    from .conftest import CASES

    raw = yaml.safe_load((CASES / "skidpad.yaml").read_text())
    for given, want in ((None, layered), (True, True), (False, False)):
        mesh = {"preset": preset} | ({} if given is None else {"aero_layers": given})
        assert CaseConfig.from_mapping(raw | {"mesh": mesh}, CASES.resolve()).mesh.aero_layers is want


def test_aero_layers_must_be_a_boolean() -> None:
    import yaml

    from cfdsetup.config import CaseConfig

    from .conftest import CASES

    raw = yaml.safe_load((CASES / "skidpad.yaml").read_text()) | {"mesh": {"aero_layers": "yes please"}}
    with pytest.raises(ConfigError, match="aero_layers"):
        CaseConfig.from_mapping(raw, CASES.resolve())


@pytest.mark.parametrize("preset", ["coarse", "default"])
def test_summary_says_which_walls_get_layers(preset) -> None:
    # summary.txt: each wall's prism layer count as both solvers get it (numerics.case_part_layers), and a bare
    # wing says why (the preset's mesh.aero_layers)
    import re

    import yaml

    from cfdsetup.case import prepare_case
    from cfdsetup.config import CaseConfig
    from cfdsetup.numerics import case_part_layers
    from cfdsetup.summary import summary_text

    from .conftest import CASES

    raw = yaml.safe_load((CASES / "skidpad.yaml").read_text()) | {"mesh": {"preset": preset}}
    ctx = prepare_case(CaseConfig.from_mapping(raw, CASES.resolve()))
    text, stacks = summary_text(ctx), case_part_layers(ctx)
    for name in ("body", "front_wing", "rear_wing", "wheel_FL"):
        line = next(x for x in text.splitlines() if re.match(rf"\s+{name}\s+level ", x))
        n = stacks[name].n_layers
        assert line.endswith(f", {n} prism layers" if n else ", no prism layers (mesh.aero_layers false)"), line
    assert (stacks["front_wing"].n_layers > 0) is (preset == "coarse")


@pytest.mark.parametrize("direction", ["left", "right"])
def test_straight_case_posed_as_its_turn(direction) -> None:
    # straight_pose: turn: the straight car with its turn's roll, steer and sideslip, no rotating frame. Reference:
    # the turn itself: every posed part is the turn's part moved by the turn's radius along x (the pose in the
    # car's frame is the same), and each wheel rolls at V cos(theta) / r, theta its heading from the path:
    # the rear wheels yawed by the sideslip, the fronts by steer - sideslip (in the turn's sense)
    import copy
    from pathlib import Path

    import yaml

    from cfdsetup.case import prepare_case
    from cfdsetup.config import CaseConfig
    from cfdsetup.summary import summary_text

    cases = Path(__file__).resolve().parent.parent / "cases"
    raw = yaml.safe_load((cases / "skidpad.yaml").read_text())
    raw.update({"mesh": {"preset": "coarse"}, "solvers": ["openfoam"]})
    raw["operating_point"] = dict(raw["operating_point"], direction=direction)
    turn = prepare_case(CaseConfig.from_mapping(raw, cases))
    posed = prepare_case(CaseConfig.from_mapping(copy.deepcopy(raw) | {"straight": True, "straight_pose": "turn"}, cases))
    level = prepare_case(CaseConfig.from_mapping(copy.deepcopy(raw) | {"straight": True}, cases))
    s = 1.0 if direction == "left" else -1.0
    assert turn.steady is not None and posed.steady is None and posed.omega_z_rad_s == 0.0
    shift = np.array([s * turn.radius_m, 0.0, 0.0])
    for pt, pp in zip(turn.parts, posed.parts, strict=True):
        assert pt.name == pp.name
        assert np.allclose(pp.mesh.vertices + shift, pt.mesh.vertices, rtol=0, atol=1e-9), pt.name
    # the level twin is not posed: its parts are not the turn's (the roll alone moves the body by millimetres)
    body = [p.name for p in level.parts].index("body")
    assert np.abs(level.parts[body].mesh.vertices + shift - turn.parts[body].mesh.vertices).max() > 1e-3
    st = turn.steady
    beta, v = float(st["sideslip_rad"]), posed.speed_m_s
    inner, outer = float(st["steer_inner_rad"]), float(st["steer_outer_rad"])
    steer = {"FL": inner, "FR": outer} if direction == "left" else {"FL": outer, "FR": inner}
    for w in posed.pose.wheels:
        sense = 1.0 if np.cross(w.axis, [0.0, 0.0, 1.0])[1] > 0 else -1.0  # the CAD's axis may point either way
        t = sense * np.cross(w.axis, [0.0, 0.0, 1.0])  # rolling direction, forward
        theta = math.atan2(-t[0], t[1])  # counter-clockwise from +y (the path)
        want = s * (steer[w.role[-2:]] - beta) if w.role[-2] == "F" else -s * beta
        # 1e-9 rad: the demo car's wheel axes are measured from its CAD (a fit to the wheel's vertices), exact to that
        # fit's round-off (1.1e-12 rad with numpy 1.24 / trimesh 4.6, the floors; 0 with the current versions)
        assert theta == pytest.approx(want, abs=1e-9), w.role
        assert sense * w.omega_rad_s * w.rolling_radius_m == pytest.approx(v * math.cos(want), rel=1e-9), w.role
    assert posed.pose.to_centre == turn.pose.to_centre
    # ignored for a turn: the same pose as without it
    turn2 = prepare_case(CaseConfig.from_mapping(copy.deepcopy(raw) | {"straight_pose": "turn"}, cases))
    assert turn2.posed_state is None and all(np.array_equal(turn2.pose.matrices[n], m) for n, m in turn.pose.matrices.items())
    assert f"posed as its {direction} turn R = 8.125 m" in summary_text(posed)
    with pytest.raises(ConfigError, match=r"straight_pose = 'rolled': must be one of level, turn"):
        CaseConfig.from_mapping(copy.deepcopy(raw) | {"straight": True, "straight_pose": "rolled"}, cases)


def test_pose_as_turn_from_the_command_line(tmp_path) -> None:
    # csm case --pose-as-turn (implies --straight): the manifest says so and holds the turn's state it is posed in
    from vehdyn.cli import main

    from .conftest import CASES

    out = tmp_path / "posed"
    assert main(["case", str(CASES / "skidpad.yaml"), "-o", str(out), "--solver", "openfoam", "--no-preview",
                 "--preset", "coarse", "--pose-as-turn"]) == 0
    man = json.loads((out / "manifest.json").read_text())
    assert man["straight"] is True and man["straight_pose"] == "turn" and man["omega_z_rad_s"] == 0.0
    assert man["operating_point"] is None  # a straight case has no operating point of its own
    ref = json.loads(subprocess.run([sys.executable, "-m", "vehdyn.cli", "solve", str(CASES / "skidpad.yaml"), "--json"],
                                    capture_output=True, text=True, check=True).stdout)
    for k in ("roll_deg", "sideslip_deg", "steer_inner_deg", "steer_outer_deg"):
        assert man["straight_pose_state"][k] == pytest.approx(ref[k], rel=1e-12), k
    assert "posed as its left turn" in (out / "summary.txt").read_text()


def test_turn_and_twin_limit_only_the_convection_gradient(tmp_path) -> None:
    # session 19: SRFSimpleFoam's turbulence model holds the absolute velocity, so the turbulence model's and
    # the forces objects' gradients are named grad(U) in a turn as in its twin. A scheme entry for grad(U) or
    # grad(Urel) would treat the two differently (it did: the twin ran them limited, 1.3-1.4x slower); the
    # convection names its limited gradient instead. Both cases' fvSchemes must then be one text up to the name.
    import copy
    from pathlib import Path

    import yaml

    from cfdsetup.case import prepare_case, write_case
    from cfdsetup.config import CaseConfig

    cases = Path(__file__).resolve().parent.parent / "cases"
    raw = yaml.safe_load((cases / "skidpad.yaml").read_text())
    raw.update({"mesh": {"preset": "coarse"}, "solvers": ["openfoam"]})
    text = {}
    for label, straight in (("turn", False), ("twin", True)):
        r = copy.deepcopy(raw) | {"straight": straight}
        out = write_case(prepare_case(CaseConfig.from_mapping(r, cases)), tmp_path / label, previews=False)
        text[label] = (out / "openfoam" / "system" / "fvSchemes").read_text()
    assert "div(phi,Urel) bounded Gauss linearUpwind limited;" in text["turn"]
    assert "div(phi,U) bounded Gauss linearUpwind limited;" in text["twin"]
    for t in text.values():
        entries = [ln.split() for ln in t.split("gradSchemes", 1)[1].split("}", 1)[0].splitlines()]
        names = {e[0]: " ".join(e[1:]) for e in entries if e and not e[0].startswith(("//", "{"))}
        assert names["limited"] == "cellLimited Gauss linear 1;" and names["default"] == "Gauss linear;"
        assert not {"grad(U)", "grad(Urel)"} & set(names), names
    assert text["turn"].replace("Urel", "U") == text["twin"]
