"""Sweep builder: determinism, skipped points, resume after a kill, shared geometry, partial rebuilds.

No solver runs here: building a coarse OpenFOAM-only case of the demo car takes ~0.1 s.
"""

from __future__ import annotations

import csv
import hashlib
import json
import math
import subprocess
import sys
import textwrap
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from cfdsetup import sweep as sw
from cfdsetup.sweep import SweepSpec, build_sweep, case_name, load_sweep, quantize
from cfdsetup.sweep import build as sw_build
from vehdyn.constants import GRAVITY_M_S2
from vehdyn.errors import ConfigError, DataError

from .conftest import CASES, ROOT

OVERRIDES = {"mesh": {"preset": "coarse"}, "solvers": ["openfoam"], "openfoam": {"iterations": 5}}


def spec(points: dict[str, Any], tmp: Path | None = None, **top: Any) -> SweepSpec:
    data: dict[str, Any] = {"name": "t", "base": str(CASES / "skidpad.yaml"), "overrides": OVERRIDES,
                            "points": points, "straight_reference": False}
    data.update(top)
    return SweepSpec.from_mapping(data, tmp or CASES)


def rows(out: Path) -> list[dict[str, str]]:
    with (out / "sweep.csv").open() as fh:
        return list(csv.DictReader(fh))


def snapshot(root: Path) -> dict[str, tuple[int, int, int]]:
    """Every path under root with (inode, size, mtime_ns): a re-run must not touch any of them."""
    return {str(p.relative_to(root)): (p.stat().st_ino, p.stat().st_size, p.stat().st_mtime_ns)
            for p in sorted(root.rglob("*")) if p.name != ".csm_sweep.lock"}


def verify_case(case: Path) -> None:
    """A complete case: every file listed in its manifest exists with the recorded sha256."""
    man = json.loads((case / "manifest.json").read_text())
    assert man["files"], case
    for rel, digest in man["files"].items():
        assert hashlib.sha256((case / rel).read_bytes()).hexdigest() == digest, f"{case}/{rel}"
    assert (case / sw.POINT_FILE).is_file()


# ----------------------------------------------------------------------------------------------
# names and spec
# ----------------------------------------------------------------------------------------------

def test_case_names_from_values() -> None:
    assert case_name("c", {"speed_m_s": 11.0, "ride_height_front_m": 0.035}) == "c_v11_hf35"
    assert case_name("c", {"ride_height_rear_m": 0.0275, "radius_m": 8.125}) == "c_r8p125_hr27p5"  # VARIABLES order
    assert case_name("c", {"extra_yaw_deg": -1.25}) == "c_yawm1p25"
    # the name is the value: values are rounded to the name's resolution (4 decimals in name units)
    assert quantize("ride_height_front_m", 0.0234567891) == pytest.approx(0.0234568, abs=1e-15)
    long = case_name("c", {k: 12.3456 if "ride" not in k else 0.0123456 for k in sw.VARIABLES})
    assert len(long) <= 64 and long == case_name("c", {k: 12.3456 if "ride" not in k else 0.0123456 for k in sw.VARIABLES})


def test_grid_and_derived_radius() -> None:
    s = spec({"grid": {"speed_m_s": {"start": 10.0, "stop": 12.0, "step": 1.0},
                       "ride_height_front_m": {"start": 0.02, "stop": 0.03, "num": 2}}})
    assert [p.name for p in s.points] == ["c_v10_hf20", "c_v10_hf30", "c_v11_hf20", "c_v11_hf30", "c_v12_hf20", "c_v12_hf30"]
    assert all(p.radius_m == 8.125 and p.lateral_accel_g is None for p in s.points)
    assert s.points[0].ride_height_rear_m == 0.035  # from the base case
    # speed and lateral acceleration fix the radius: R = V^2/(g ay), rounded to 1e-4 m
    s2 = spec({"grid": {"speed_m_s": [10.0], "lateral_accel_g": [1.0]}})
    assert s2.points[0].radius_m == pytest.approx(100.0 / GRAVITY_M_S2, abs=5e-5)
    assert s2.points[0].speed_m_s == 10.0 and s2.points[0].lateral_accel_g is None


def test_lhs_is_seeded_and_stratified() -> None:
    pts = {"lhs": {"samples": 20, "seed": 7, "ranges": {"speed_m_s": [4.0, 11.0], "ride_height_front_m": [0.015, 0.04]}}}
    a, b = spec(pts), spec(pts)
    assert [p.name for p in a.points] == [p.name for p in b.points]
    c = spec({"lhs": dict(pts["lhs"], seed=8)})
    assert [p.name for p in a.points] != [p.name for p in c.points]
    v = np.array([p.speed_m_s for p in a.points])
    h = np.array([p.ride_height_front_m for p in a.points])
    assert v.min() >= 4.0 and v.max() <= 11.0 and h.min() >= 0.015 and h.max() <= 0.04
    # Latin hypercube: exactly one sample in each of the 20 equal bins of every variable
    # (values are rounded to 1e-4 in name units, far below a bin width of 0.35 m/s or 1.25 mm)
    for x, lo, hi in ((v, 4.0, 11.0), (h, 0.015, 0.04)):
        bins = np.floor((x - lo) / (hi - lo) * 20).clip(0, 19)
        assert sorted(bins.astype(int).tolist()) == list(range(20))


def test_table_points(tmp_path) -> None:
    (tmp_path / "pts.csv").write_text("speed_m_s,ride_height_rear_m,extra_yaw_deg\n10,0.03,\n11,,1.5\n")
    s = spec({"table": "pts.csv"}, tmp_path)
    assert [p.name for p in s.points] == ["c_v10_hr30_yaw0", "c_v11_hr35_yaw1p5"]
    assert s.points[1].extra_yaw_rad == pytest.approx(math.radians(1.5), abs=1e-15)
    (tmp_path / "bad.csv").write_text("speed_m_s,ride_height_mm\n10,30\n")
    with pytest.raises(ConfigError, match="unknown variable 'ride_height_mm'"):
        spec({"table": "bad.csv"}, tmp_path)
    (tmp_path / "bad2.csv").write_text("speed_m_s\nfast\n")
    with pytest.raises(DataError, match="line 2, column speed_m_s = 'fast'"):
        spec({"table": "bad2.csv"}, tmp_path)


@pytest.mark.parametrize("points,top,match", [
    ({"grid": {"speed_ms": [10]}}, {}, "unknown variable 'speed_ms'"),
    ({"grid": {"speed_m_s": [10]}, "lhs": {}}, {}, "exactly one of grid"),
    ({"grid": {"speed_m_s": [200]}}, {}, r"points.grid.speed_m_s\[0\] = 200 m/s: must be in \[0.1, 150\]"),
    ({"grid": {"speed_m_s": [10], "radius_m": [8], "lateral_accel_g": [1]}}, {}, "give two at most"),
    ({"grid": {"speed_m_s": ["1e3"]}}, {}, "must be a number"),
    ({"grid": {"speed_m_s": [10]}}, {"bogus": 1}, "sweep: unknown key.*bogus"),
    ({"grid": {"speed_m_s": [10]}}, {"overrides": {"mesh": {"preset": "huge"}}}, "base case .*mesh.preset"),
    ({"grid": {"speed_m_s": [10]}}, {"overrides": {"operating_point": {}}}, "overrides.operating_point"),
    ({"grid": {"speed_m_s": [10]}}, {"slurm": {"partition": "debug; rm -rf /"}}, "slurm.partition"),
    ({"lhs": {"samples": 5, "seed": -1, "ranges": {"speed_m_s": [4, 8]}}}, {}, "seed"),
    ({"grid": {"speed_m_s": [10]}}, {"straight_reference": "posed"},
     r"straight_reference = 'posed': must be true \(or level.*\), turn .* or false"),
])
def test_spec_errors_name_the_key(points, top, match) -> None:
    with pytest.raises(ConfigError, match=match):
        spec(points, **top)


def test_shipped_specs_load() -> None:
    paper = load_sweep(CASES / "aeromap_paper.yaml")
    assert paper.varied == ("radius_m", "speed_m_s", "ride_height_front_m", "ride_height_rear_m")
    v = sorted({p.speed_m_s for p in paper.points})
    h = sorted({p.ride_height_front_m for p in paper.points})
    assert v[0] == 4.0 and v[-1] == 32.0 and h[0] == 0.015 and h[-1] == 0.04  # the paper's ranges
    assert paper.base_raw["openfoam"]["geometry"] == "transform"
    ci = load_sweep(CASES / "sweep_ci.yaml")
    assert len(ci.points) == 2 and ci.solvers == ("openfoam",)


# ----------------------------------------------------------------------------------------------
# build
# ----------------------------------------------------------------------------------------------

def test_build_is_deterministic_and_rerun_changes_nothing(tmp_path) -> None:
    s = spec({"grid": {"speed_m_s": [10.0, 11.0]}}, straight_reference=True)
    a = build_sweep(s, tmp_path / "a")
    build_sweep(s, tmp_path / "b")
    assert a.built == ("c_v10", "c_v11", "s_v10_hf35_hr35", "s_v11_hf35_hr35") and not a.skipped
    assert (tmp_path / "a" / "sweep.csv").read_bytes() == (tmp_path / "b" / "sweep.csv").read_bytes()
    for n in a.built:  # byte-identical case files
        ma = json.loads((tmp_path / "a" / "cases" / n / "manifest.json").read_text())
        mb = json.loads((tmp_path / "b" / "cases" / n / "manifest.json").read_text())
        assert ma["files"] == mb["files"]
    r = {x["name"]: x for x in rows(tmp_path / "a")}
    assert r["c_v11"]["straight_case"] == "s_v11_hf35_hr35" and r["s_v11_hf35_hr35"]["kind"] == "straight"
    # derived operating point in sweep.csv: ay = V^2/(g R), yaw rate V/R (closed forms, to rounding)
    assert float(r["c_v11"]["op_lateral_accel_g"]) == pytest.approx(121.0 / 8.125 / GRAVITY_M_S2, rel=1e-12)
    assert float(r["c_v11"]["op_yaw_rate_rad_s"]) == pytest.approx(11.0 / 8.125, rel=1e-12)
    before = snapshot(tmp_path / "a")
    again = build_sweep(s, tmp_path / "a")
    assert again.built == () and len(again.unchanged) == 4
    assert snapshot(tmp_path / "a") == before  # no file written, replaced or touched


def test_references_posed_as_their_turns(tmp_path) -> None:
    # straight_reference: turn gives every built corner its own straight case in that corner's pose (roll, steer,
    # sideslip, ride heights, offsets) at its speed, so the change against it is the curved flow's alone
    s = spec({"grid": {"speed_m_s": [10.0, 11.0], "extra_yaw_deg": [0.0, 1.0]}}, straight_reference="turn")
    assert (s.straight_reference, s.straight_pose) == (True, "turn")
    rep = build_sweep(s, tmp_path / "t")
    corners = ("c_v10_yaw0", "c_v10_yaw1", "c_v11_yaw0", "c_v11_yaw1")
    assert rep.built == (*corners, *("t" + c[1:] for c in corners)) and not rep.skipped
    r = {x["name"]: x for x in rows(tmp_path / "t")}
    level = build_sweep(spec({"grid": {"speed_m_s": [11.0]}}, straight_reference=True), tmp_path / "l")
    assert level.built == ("c_v11", "s_v11_hf35_hr35")
    lv = {x["name"]: x for x in rows(tmp_path / "l")}
    assert lv["s_v11_hf35_hr35"]["straight_pose"] == "level" and lv["s_v11_hf35_hr35"]["op_roll_rad"] == ""

    def body_z_row(name: str, out: str = "t") -> list[float]:
        # the lab z components of the body's design axes: a lab yaw leaves them alone, roll and pitch do not
        m = json.loads((tmp_path / out / "cases" / name / "manifest.json").read_text())
        return m["parts"]["body"]["matrix"][2][:3]

    def yaw_to_flow_deg(name: str) -> float:
        # the body's heading against the case's own flow direction (path tangent): sideslip plus the extra yaw
        m = json.loads((tmp_path / "t" / "cases" / name / "manifest.json").read_text())
        ex, tang = np.array(m["parts"]["body"]["matrix"])[:2, 0], np.array(m["reference"]["path_tangent"])[:2]
        return math.degrees(math.atan2(tang[0] * ex[1] - tang[1] * ex[0], tang @ ex))

    assert abs(yaw_to_flow_deg("t_v11_yaw1") - yaw_to_flow_deg("t_v11_yaw0")) == pytest.approx(1.0, abs=1e-9)
    for c in corners:
        t = "t" + c[1:]
        assert yaw_to_flow_deg(t) == pytest.approx(yaw_to_flow_deg(c), abs=1e-9)
        assert r[c]["straight_case"] == t and r[t]["kind"] == "straight" and r[t]["straight_pose"] == "turn"
        assert r[c]["straight_pose"] == ""
        # the turn it is posed as, recorded: radius, direction, offsets; its state is the corner's to the digit
        # (the same vehdyn solve)
        for k in ("radius_m", "direction", "extra_yaw_deg", "op_speed_m_s", "op_roll_rad", "op_sideslip_rad",
                  "op_steer_inner_rad", "op_steer_outer_rad"):
            assert r[t][k] == r[c][k], k
        man = json.loads((tmp_path / "t" / "cases" / t / "manifest.json").read_text())
        assert man["straight"] is True and man["straight_pose"] == "turn" and man["omega_z_rad_s"] == 0.0
        assert body_z_row(t) == pytest.approx(body_z_row(c), abs=1e-12)
    # the level reference of the same corner is not rolled: its body's z row differs by the roll (~1 deg)
    assert body_z_row("c_v11", "l") == pytest.approx(body_z_row("c_v11_yaw0"), abs=1e-12)
    dz = np.subtract(body_z_row("s_v11_hf35_hr35", "l"), body_z_row("c_v11_yaw0"))
    assert np.abs(dz).max() > 0.01
    again = build_sweep(s, tmp_path / "t")
    assert again.built == () and len(again.unchanged) == 8


def test_skipped_points_with_reasons(tmp_path) -> None:
    # skidpad R = 8.125 m: 11 m/s drives; 12 m/s (1.81 G) saturates the tyres (limit ~11.7 m/s);
    # 13 m/s (V^2/(g R) = 2.12 G) is above the car's 2 G cap; 5 deg of extra roll at 15 mm puts the front wing
    # in the ground. None of them is fatal.
    (tmp_path / "p.csv").write_text("speed_m_s,ride_height_front_m,ride_height_rear_m,extra_roll_deg\n"
                                    "11,0.035,0.035,0\n12,0.035,0.035,0\n13,0.035,0.035,0\n11,0.015,0.015,5\n")
    rep = build_sweep(spec({"table": "p.csv"}, tmp_path), tmp_path / "out")
    r = {x["name"]: x for x in rows(tmp_path / "out")}
    assert rep.built == ("c_v11_hf35_hr35_roll0",)
    code = {n: x["reason_code"] for n, x in r.items()}
    assert code == {"c_v11_hf35_hr35_roll0": "", "c_v12_hf35_hr35_roll0": "tyre_saturation",
                    "c_v13_hf35_hr35_roll0": "lateral_g_cap", "c_v11_hf15_hr15_roll5": "ground_intersection"}
    assert "front axle demand" in r["c_v12_hf35_hr35_roll0"]["reason"]
    cap_reason = r["c_v13_hf35_hr35_roll0"]["reason"]
    assert f"{169.0 / 8.125 / GRAVITY_M_S2:.4f} G" in cap_reason and "cap 2 G" in cap_reason
    assert "intersects the ground" in r["c_v11_hf15_hr15_roll5"]["reason"]
    assert all(x["status"] == "skipped" and x["case_dir"] == "" for n, x in r.items() if code[n])
    assert sorted(p.name for p in (tmp_path / "out" / "cases").iterdir()) == ["c_v11_hf35_hr35_roll0"]


def test_no_duplicated_geometry(tmp_path) -> None:
    s = spec({"grid": {"ride_height_front_m": [0.03, 0.035, 0.04]}})
    rep = build_sweep(s, tmp_path)
    assert len(rep.built) == 3
    cases = [tmp_path / "cases" / n for n in rep.built]
    design = sorted(p.name for p in (cases[0] / "openfoam/constant/triSurface/design").iterdir())
    assert "body.stl" in design and len(design) == 7  # the demo car: body, two wings, four wheels
    for part in design:
        st = [(c / "openfoam/constant/triSurface/design" / part).stat() for c in cases]
        assert len({x.st_ino for x in st}) == 1, part  # one file on disk ...
        assert st[0].st_nlink == 4  # ... linked by the 3 cases and the store
    # wake zones depend on R only: shared as well at one radius
    wakes = [(c / "openfoam/constant/triSurface/wake_inner.stl").stat().st_ino for c in cases]
    assert len(set(wakes)) == 1
    # reported disk = unique inodes actually on disk (apparent sizes)
    seen: dict[int, int] = {}
    for p in tmp_path.rglob("*"):
        if p.is_file() and ("cases" in p.parts or "store" in p.parts):
            seen[p.stat().st_ino] = p.stat().st_size
    assert rep.total_bytes == sum(seen.values())
    # the car is held once, not three times: the two extra apparent copies of every design STL are not on disk
    car_bytes = sum((cases[0] / "openfoam/constant/triSurface/design" / part).stat().st_size for part in design)
    assert rep.apparent_bytes - rep.total_bytes >= 2 * car_bytes
    r = rows(tmp_path)
    assert all(int(x["disk_bytes"]) < int(x["shared_bytes"]) for x in r)
    for c in cases:
        verify_case(c)


def test_changed_spec_rebuilds_only_changed_points(tmp_path, caplog) -> None:
    out = tmp_path / "out"
    build_sweep(spec({"grid": {"speed_m_s": [10.0, 11.0]}}), out)
    ino = {n: (out / "cases" / n / "manifest.json").stat().st_ino for n in ("c_v10", "c_v11")}
    # a point added: only it is built, the others are not touched
    rep = build_sweep(spec({"grid": {"speed_m_s": [9.0, 10.0, 11.0]}}), out)
    assert rep.built == ("c_v9",) and set(rep.unchanged) == {"c_v10", "c_v11"}
    assert {n: (out / "cases" / n / "manifest.json").stat().st_ino for n in ino} == ino
    # a point removed: its case is kept (it may hold results) and reported, pruned on request
    rep = build_sweep(spec({"grid": {"speed_m_s": [10.0, 11.0]}}), out)
    assert rep.built == () and rep.stale == ("c_v9",)
    assert [x["name"] for x in rows(out)] == ["c_v10", "c_v11"]
    rep = build_sweep(spec({"grid": {"speed_m_s": [10.0, 11.0]}}), out, prune=True)
    assert not (out / "cases" / "c_v9").exists()
    # a changed base input (iterations) changes every point's hash: all are rebuilt in place
    over = dict(OVERRIDES, openfoam={"iterations": 7})
    rep = build_sweep(spec({"grid": {"speed_m_s": [10.0, 11.0]}}, overrides=over), out)
    assert rep.built == ("c_v10", "c_v11")
    assert json.loads((out / "cases/c_v10/manifest.json").read_text())["openfoam"]["iterations"] == 7
    # the store keeps only what cases still link to
    assert all(p.stat().st_nlink > 1 for p in (out / "store").rglob("*") if p.is_file())


def test_resume_after_exception(tmp_path, monkeypatch) -> None:
    s = spec({"grid": {"speed_m_s": [8.0, 9.0, 10.0, 11.0]}})
    real = sw_build.write_case
    calls = {"n": 0}

    def failing(ctx, out, **kw):  # the 3rd case dies half-way through its files
        calls["n"] += 1
        if calls["n"] == 3:
            (Path(out).parent / f".{Path(out).name}.tmp-half").mkdir(parents=True)
            raise KeyboardInterrupt
        return real(ctx, out, **kw)

    monkeypatch.setattr(sw_build, "write_case", failing)
    with pytest.raises(KeyboardInterrupt):
        build_sweep(s, tmp_path)
    assert sorted(p.name for p in (tmp_path / "cases").iterdir()) == ["c_v8", "c_v9"]
    for c in (tmp_path / "cases").iterdir():
        verify_case(c)
    monkeypatch.setattr(sw_build, "write_case", real)
    rep = build_sweep(s, tmp_path)
    assert rep.built == ("c_v10", "c_v11") and rep.unchanged == ("c_v8", "c_v9")
    assert not (tmp_path / sw.STAGING_DIR).exists()
    for c in (tmp_path / "cases").iterdir():
        verify_case(c)


def test_resume_after_kill(tmp_path) -> None:
    # a real SIGKILL in the middle of the 3rd case's OpenFOAM files: no cleanup code runs
    (tmp_path / "spec.yaml").write_text(textwrap.dedent(f"""\
        name: kill
        base: {CASES / 'skidpad.yaml'}
        overrides: {{mesh: {{preset: coarse}}, solvers: [openfoam], openfoam: {{iterations: 5}}}}
        points: {{grid: {{speed_m_s: [8.0, 9.0, 10.0, 11.0]}}}}
        straight_reference: false
        """))
    script = textwrap.dedent(f"""\
        import os, signal, cfdsetup.case as case, cfdsetup.openfoam as of
        from cfdsetup.sweep import load_sweep, build_sweep
        real = of.write_openfoam_case
        n = [0]
        def killer(out, inputs):
            n[0] += 1
            written = real(out, inputs)
            if n[0] == 3:
                os.kill(os.getpid(), signal.SIGKILL)
            return written
        case.write_openfoam_case = killer
        build_sweep(load_sweep({str(tmp_path / 'spec.yaml')!r}), {str(tmp_path / 'out')!r})
        """)
    r = subprocess.run([sys.executable, "-c", script], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert r.returncode == -9, r.stderr[-2000:]
    out = tmp_path / "out"
    assert sorted(p.name for p in (out / "cases").iterdir()) == ["c_v8", "c_v9"]  # no half case
    assert list((out / sw.STAGING_DIR).iterdir())  # the killed case's temporary files are still there
    rep = build_sweep(load_sweep(tmp_path / "spec.yaml"), out)
    assert rep.built == ("c_v10", "c_v11") and rep.unchanged == ("c_v8", "c_v9")
    assert not (out / sw.STAGING_DIR).exists()
    for c in (out / "cases").iterdir():
        verify_case(c)
    assert [x["status"] for x in rows(out)] == ["built"] * 4


def test_parallel_build_equals_serial(tmp_path) -> None:
    s = spec({"grid": {"speed_m_s": [7.0, 8.0, 9.0, 10.0, 11.0]}})
    a = build_sweep(s, tmp_path / "a", jobs=1)
    b = build_sweep(s, tmp_path / "b", jobs=2)
    assert a.built == b.built
    assert (tmp_path / "a" / "sweep.csv").read_bytes() == (tmp_path / "b" / "sweep.csv").read_bytes()


def test_cli_sweep(tmp_path, capsys) -> None:
    from cfdsetup.sweep_cli import sweep_main

    (tmp_path / "s.yaml").write_text(f"name: cli\nbase: {CASES / 'skidpad.yaml'}\noverrides: {{mesh: {{preset: coarse}}, "
                                     "solvers: [openfoam]}\npoints: {grid: {speed_m_s: [11.0, 13.0]}}\n"
                                     "straight_reference: false\n")
    assert sweep_main([str(tmp_path / "s.yaml"), "-o", str(tmp_path / "o"), "--no-progress"]) == 0
    out = capsys.readouterr().out
    assert "1 case(s)" in out and "skipped: 1 lateral_g_cap" in out and "per case" in out
    (tmp_path / "bad.yaml").write_text("name: cli\nbase: nope.yaml\npoints: {grid: {speed_m_s: [11]}}\n")
    assert sweep_main([str(tmp_path / "bad.yaml"), "-o", str(tmp_path / "o2")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "base = 'nope.yaml'" in err
