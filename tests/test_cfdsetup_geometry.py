"""cfdsetup geometry: pose against the solved operating point, measured back from the written STLs."""

from __future__ import annotations

import copy
import math
from pathlib import Path

import numpy as np
import pytest
import trimesh
import yaml

from cfdsetup.case import prepare_case, write_case
from cfdsetup.config import CaseConfig
from cfdsetup.domain import build_sector
from cfdsetup.pose import replay
from vehdyn.errors import ConfigError, GeometryError

from .conftest import CASES

BASE = yaml.safe_load((CASES / "skidpad.yaml").read_text())


def make(tmp: Path | None = None, **over) -> CaseConfig:
    raw = copy.deepcopy(BASE)
    raw["mesh"] = {"preset": "coarse"}
    raw["solvers"] = ["openfoam"]
    for k, v in over.items():
        if k == "direction":
            raw["operating_point"]["direction"] = v
        else:
            raw[k] = v
    return CaseConfig.from_mapping(raw, CASES.resolve())


@pytest.fixture(scope="module")
def left_case(tmp_path_factory):
    out = tmp_path_factory.mktemp("cases") / "left"
    ctx = prepare_case(make())
    write_case(ctx, out, previews=False)
    return ctx, out


def principal_axes(mesh: trimesh.Trimesh) -> np.ndarray:
    return np.asarray(mesh.principal_inertia_vectors)


def test_reference_point_at_radius_heading_tangent(left_case) -> None:
    ctx, _ = left_case
    st = ctx.steady
    assert ctx.pose.reference_point_m == pytest.approx((8.125, 0.0, 0.0), abs=1e-12)
    # CG ground point from the posed wheel centres (exact rigid transform): at distance R from the turn centre
    w = {b.role: np.array(b.origin_m) for b in ctx.pose.wheels}
    front = 0.5 * (w["wheel_FL"] + w["wheel_FR"])
    rear = 0.5 * (w["wheel_RL"] + w["wheel_RR"])
    cg = rear + ctx.cfg.vehicle.front_weight_fraction * (front - rear)
    assert math.hypot(cg[0], cg[1]) == pytest.approx(8.125, abs=1e-12)
    heading = (front - rear)[:2] / np.linalg.norm((front - rear)[:2])
    # heading = path tangent (+y) turned outward by the sideslip beta
    assert math.atan2(-heading[0], heading[1]) == pytest.approx(-float(st["sideslip_rad"]), abs=1e-12)


def _read_stl(out: Path, name: str) -> trimesh.Trimesh:
    return trimesh.load(str(out / "openfoam" / "constant" / "triSurface" / f"{name}.stl"), force="mesh")


def test_angles_measured_from_written_stls(left_case) -> None:
    ctx, out = left_case
    st = ctx.steady
    # body: symmetric about its own x-z plane, so one principal axis is exactly its lateral axis.
    # ASCII STL keeps ~7 significant digits: tolerance 1e-5 rad.
    body = _read_stl(out, "body")
    ey = max(principal_axes(body), key=lambda v: abs(v @ np.array([-1.0, 0.0, 0.0])))
    ey = ey if ey[0] < 0 else -ey  # body left points to the turn centre (-x) for a left turn
    roll = math.asin(ey[2])
    assert roll == pytest.approx(float(st["roll_rad"]), abs=1e-5)
    yaw = math.atan2(-ey[1], -ey[0])  # lateral axis (-x at zero yaw) turned by the yaw psi = -beta
    assert yaw == pytest.approx(-float(st["sideslip_rad"]), abs=1e-5)
    # front wheels: cylinder axis = principal axis of the smallest extent; steer = angle to the car's lateral axis
    lat_car = np.array([-math.cos(-float(st["sideslip_rad"])), -math.sin(-float(st["sideslip_rad"])), 0.0])
    for name, key in (("wheel_FL", "steer_inner_rad"), ("wheel_FR", "steer_outer_rad")):
        m = _read_stl(out, name)
        axes = principal_axes(m)
        ax = max(axes, key=lambda v: abs(v @ lat_car))
        ax = ax if ax @ lat_car > 0 else -ax
        ang = math.atan2(lat_car[0] * ax[1] - lat_car[1] * ax[0], lat_car @ ax)
        assert ang == pytest.approx(float(st[key]), abs=1e-5), name


def test_posed_parts_equal_operation_replay(left_case) -> None:
    # the operation list (what the STAR macro applies) and the composed matrices (OpenFOAM) agree
    ctx, _ = left_case
    for p in ctx.parts:
        v0 = ctx.design_parts[p.name][1].vertices
        assert np.abs(replay(ctx.pose.operations, p.name, v0) - p.mesh.vertices).max() < 1e-9


def test_wheel_surface_matches_ground_at_contact(left_case) -> None:
    ctx, _ = left_case
    om = ctx.pose.omega_z_rad_s
    rw = ctx.cfg.vehicle.loaded_radius_m
    for w in ctx.pose.wheels:
        c = np.array(w.origin_m)
        contact = c - np.array([0.0, 0.0, rw])
        spin = np.cross(w.omega_rad_s * np.array(w.axis), contact - c)
        ground = -np.cross([0.0, 0.0, om], contact)
        heading = np.cross(w.axis, [0.0, 0.0, 1.0])
        assert spin @ heading == pytest.approx(ground @ heading, rel=1e-12)
    inner = {w.role: w.omega_rad_s for w in ctx.pose.wheels}
    assert inner["wheel_FL"] < inner["wheel_FR"] and inner["wheel_RL"] < inner["wheel_RR"]


def test_left_right_mirror() -> None:
    left = prepare_case(make())
    right = prepare_case(make(direction="right"))
    swap = {"wheel_FL": "wheel_FR", "wheel_FR": "wheel_FL", "wheel_RL": "wheel_RR", "wheel_RR": "wheel_RL"}
    lp = {p.name: p.mesh for p in left.parts}
    rp = {p.name: p.mesh for p in right.parts}
    for name, m in lp.items():
        mirrored = m.vertices * np.array([-1.0, 1.0, 1.0])
        other = rp[swap.get(name, name)].vertices
        # the demo car is symmetric: the mirror image is the same vertex set (nearest-neighbour distance)
        from scipy.spatial import cKDTree

        d, _ = cKDTree(other).query(mirrored)
        assert d.max() < 1e-9, name


def test_domain_by_radius() -> None:
    cfg = make()
    s = build_sector(cfg.domain, 8.125, 1, 3.15)
    assert s.span_deg == pytest.approx(240.0, abs=1e-9)  # the paper's 240 deg is the cap at skidpad radius
    big = build_sector(cfg.domain, 250.0, 1, 3.15)
    assert big.span_deg < 10.0
    # arc lengths at R do not depend on R once the cap is not hit: the sector tends to the straight tunnel
    tunnel = build_sector(cfg.domain, 0.0, 1, 3.15, straight=True)
    assert big.length_up_m == pytest.approx(tunnel.length_up_m, rel=1e-12)
    assert big.length_down_m == pytest.approx(tunnel.length_down_m, rel=1e-12)
    assert big.r_out_m - big.radius_m == pytest.approx(tunnel.half_width_m, rel=1e-12)


def test_deterministic_and_atomic(tmp_path, monkeypatch) -> None:
    a, b = tmp_path / "a", tmp_path / "b"
    write_case(prepare_case(make()), a, previews=False)
    write_case(prepare_case(make()), b, previews=False)
    fa = sorted(p.relative_to(a) for p in a.rglob("*") if p.is_file())
    assert fa == sorted(p.relative_to(b) for p in b.rglob("*") if p.is_file())
    for rel in fa:
        assert (a / rel).read_bytes() == (b / rel).read_bytes(), rel
    # existing folder: refused without force, untouched
    before = (a / "manifest.json").read_bytes()
    with pytest.raises(ConfigError, match="--force"):
        write_case(prepare_case(make()), a, previews=False)
    assert (a / "manifest.json").read_bytes() == before
    # a failure mid-write leaves nothing behind
    import cfdsetup.case as case_mod

    def boom(*args, **kw):
        raise RuntimeError("disk full")

    monkeypatch.setattr(case_mod, "write_openfoam_case", boom)
    with pytest.raises(RuntimeError):
        write_case(prepare_case(make()), tmp_path / "c", previews=False)
    assert not (tmp_path / "c").exists()
    assert {p.name for p in tmp_path.iterdir()} == {"a", "b"}  # no temporary folder left either


def _stl_case(tmp_path: Path, scale: float = 1.0, unit: str = "m", drop: str | None = None, open_body: bool = False):
    from cfdsetup.democar import build_demo_car
    from vehdyn.vehicle import Vehicle

    veh = Vehicle.from_yaml(CASES / "vehicles" / "ets_table1.yaml")
    parts = []
    for name, (role, m) in build_demo_car(veh).items():
        if name == drop:
            continue
        m = m.copy()
        if open_body and name == "body":
            m.update_faces(np.arange(len(m.faces)) > 0)
        m.apply_scale(scale)
        f = tmp_path / f"{name}.stl"
        m.export(f)
        parts.append({"name": name, "file": str(f), "unit": unit, "role": role})
    raw = copy.deepcopy(BASE)
    raw["geometry"] = {"parts": parts}
    return raw


def test_geometry_from_stl_files_matches_demo(tmp_path) -> None:
    raw = _stl_case(tmp_path, scale=1000.0, unit="mm")
    ctx = prepare_case(CaseConfig.from_mapping(raw, CASES.resolve()))
    demo = prepare_case(make())
    a = {p.name: p.mesh.vertices for p in ctx.parts}
    from scipy.spatial import cKDTree

    for p in demo.parts:
        # binary STL stores float32 (and reorders vertices): 2e-5 m covers float32 round-off of ~8 m coordinates
        d, _ = cKDTree(a[p.name]).query(p.mesh.vertices)
        assert d.max() < 2e-5, p.name


@pytest.mark.parametrize("kw, err, match", [
    ({"scale": 1000.0, "unit": "m"}, GeometryError, "unit"),
    ({"drop": "wheel_RL"}, ConfigError, "wheel_RL"),
    ({"open_body": True}, GeometryError, "not closed"),
])
def test_bad_geometry(tmp_path, kw, err, match) -> None:
    raw = _stl_case(tmp_path, **kw)
    with pytest.raises(err, match=match):
        prepare_case(CaseConfig.from_mapping(raw, CASES.resolve()))


def test_ground_intersection_is_refused() -> None:
    raw = copy.deepcopy(BASE)
    raw["geometry"] = {"ride_height_front_m": 0.0, "ride_height_rear_m": 0.0}
    with pytest.raises(GeometryError, match="intersects the ground"):
        prepare_case(CaseConfig.from_mapping(raw, CASES.resolve()))


@pytest.mark.parametrize("over, match", [
    ({"mesh": {"preset": "ultra"}}, "mesh.preset"),
    ({"domain": {"height_m": -1}}, "domain.height_m"),
    ({"colour": "red"}, "unknown key"),
    ({"openfoam": {"formulation": "les"}}, "openfoam.formulation"),
    ({"name": "bad name\"; drop"}, "name"),
])
def test_schema_errors(over, match) -> None:
    raw = copy.deepcopy(BASE)
    raw.update(over)
    with pytest.raises(ConfigError, match=match):
        CaseConfig.from_mapping(raw, CASES.resolve())


def test_force_history_merges_restarts(tmp_path) -> None:
    # OpenFOAM writes force_<time>.dat when a restart finds an old force.dat; repeated iterations
    # (an aborted attempt) must take the later file's values, in iteration order.
    from cfdsetup.results import read_forces

    def dat(path, rows):
        path.write_text("# Time (total_x total_y total_z)\n" + "".join(
            f"{i} ({v} 0 0) ({v} 0 0) (0 0 0)\n" for i, v in rows))

    root = tmp_path / "postProcessing" / "forces_car"
    (root / "0").mkdir(parents=True)
    (root / "3").mkdir()
    dat(root / "0" / "force.dat", [(1, 1.0), (2, 2.0), (3, 3.0)])
    dat(root / "0" / "moment.dat", [(1, 1.0), (2, 2.0), (3, 3.0)])
    dat(root / "3" / "force.dat", [(4, 40.0), (5, 50.0)])  # aborted attempt
    dat(root / "3" / "moment.dat", [(4, 40.0), (5, 50.0)])
    dat(root / "3" / "force_3.dat", [(4, 4.0), (5, 5.0), (6, 6.0)])  # the restart that ran
    dat(root / "3" / "moment_3.dat", [(4, 4.0), (5, 5.0), (6, 6.0)])
    h = read_forces(tmp_path)
    assert list(h.iteration) == [1, 2, 3, 4, 5, 6]
    assert list(h.force_n[:, 0]) == [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]


def test_force_history_keeps_the_pressure_part(tmp_path) -> None:
    # OpenFOAM 1912's force.dat rows are "time (total) (pressure) (viscous)": the pressure vector is the
    # second one (body_split checks its face sums against it); a file with the total only gives nan there.
    from cfdsetup.results import read_forces

    root = tmp_path / "postProcessing" / "forces_car" / "0"
    root.mkdir(parents=True)
    (root / "force.dat").write_text("# Time total pressure viscous\n1\t(1 2 3)\t(0.5 1.5 2.5)\t(0.5 0.5 0.5)\n")
    (root / "moment.dat").write_text("# Time total\n1\t(0 0 1)\n")
    h = read_forces(tmp_path)
    assert h.force_n.tolist() == [[1.0, 2.0, 3.0]]
    assert h.pressure_force_n is not None and h.pressure_force_n.tolist() == [[0.5, 1.5, 2.5]]
    (root / "force.dat").write_text("# Time total\n1\t(1 2 3)\n")
    h = read_forces(tmp_path)
    assert h.pressure_force_n is not None and np.isnan(h.pressure_force_n).all()
