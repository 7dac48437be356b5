"""The representative demo car: sections, closed solids, placement, FSAE envelope, determinism."""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import subprocess
import sys

import numpy as np
import pytest
import trimesh
from manifold3d import Manifold, Mesh64

from cfdsetup.airfoils import naca4_camber, naca4_polygon, naca4_thickness, parse_naca4
from cfdsetup.democar import (
    FRONT_WING,
    REAR_WING,
    TYRE_WIDTH_M,
    build_demo_car,
    radiator_boxes,
    wing_sections,
    wing_solid,
)
from cfdsetup.wingsections import polygon_distance
from vehdyn.vehicle import Vehicle

from .conftest import CASES

VEH = Vehicle.from_yaml(CASES / "vehicles" / "ets_table1.yaml")
HF, HR, SINK = 0.035, 0.035, 0.01


@pytest.fixture(scope="module")
def car() -> dict[str, tuple[str, trimesh.Trimesh]]:
    return build_demo_car(VEH, HF, HR, SINK)


def _manifold(m: trimesh.Trimesh) -> Manifold:
    return Manifold(Mesh64(vert_properties=np.ascontiguousarray(m.vertices, dtype=np.float64),
                           tri_verts=np.ascontiguousarray(m.faces, dtype=np.uint64)))


def _polygon_area(p: np.ndarray) -> float:
    x, y = p[:, 0], p[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


# --- sections ----------------------------------------------------------------------------------------

def test_naca0012_ordinate_abbott_von_doenhoff() -> None:
    # Abbott & von Doenhoff (1959), appendix I, NACA 0012: y = 6.002 % of c at x = 30 %, tabulated
    # to 3 decimals: tolerance half a unit of the last digit
    assert 100 * float(naca4_thickness(np.array([0.3]), 0.12)[0]) == pytest.approx(6.002, abs=5e-4)
    # leading-edge radius r = 1.1019 t^2 (A&vD eq. 6.3): y_t^2 / (2 x) -> r as x -> 0
    x = 1e-8
    assert float(naca4_thickness(np.array([x]), 0.12)[0]) ** 2 / (2 * x) == pytest.approx(1.1019 * 0.12**2, rel=1e-3)


def test_naca4_section_area_and_camber() -> None:
    # area of a four-digit section: integral of 2 y_t = 0.68508 t c^2 (closed form of eq. 1); the
    # 40-point cosine-spaced polygon under-estimates it by < 0.3 % (chords of a convex curve)
    p = naca4_polygon("0012", 40)
    assert _polygon_area(p) == pytest.approx(0.68508 * 0.12, rel=3e-3)
    assert _polygon_area(p) > 0  # counter-clockwise
    # NACA 6412: mean line peaks at m = 6 % at p = 40 %, zero slope there, ends on the chord line
    m, pos, t = parse_naca4("6412")
    assert (m, pos, t) == (0.06, 0.4, 0.12)
    xs = np.linspace(0.0, 1.0, 100001)
    yc, dyc = naca4_camber(xs, m, pos)
    assert xs[np.argmax(yc)] == pytest.approx(0.4, abs=1e-5) and yc.max() == pytest.approx(0.06, rel=1e-9)
    assert float(naca4_camber(np.array([0.4]), m, pos)[1][0]) == pytest.approx(0.0, abs=1e-12)
    assert yc[0] == pytest.approx(0.0, abs=1e-15) and yc[-1] == pytest.approx(0.0, abs=1e-12)
    # thickness laid off perpendicular to the mean line (A&vD eq. 6.1): the upper and lower points
    # of each station are mirror images about the mean-line point, so their mid-point is (x, y_c)
    q = naca4_polygon("6412", 40)
    upper, lower = q[:40][::-1], q[39:]
    xc = 0.5 * (1.0 - np.cos(np.linspace(0.0, np.pi, 40)))
    assert 0.5 * (upper + lower) == pytest.approx(np.stack([xc, naca4_camber(xc, m, pos)[0]], axis=1), abs=1e-15)
    with pytest.raises(ValueError, match="four digits"):
        parse_naca4("641")


@pytest.mark.parametrize("wing", [FRONT_WING, REAR_WING], ids=["front", "rear"])
def test_wing_slots(wing) -> None:
    secs = wing_sections(wing)
    assert len(secs) == len(wing.elements) >= 3  # multi-element: front 3, rear 4
    for a, b in itertools.pairwise(secs):
        # the bisection places each flap at the requested slot gap to 0.1 mm (60 halvings of 0.3 m
        # are exact; the polygon distance is what was bisected on)
        assert polygon_distance(a, b) == pytest.approx(wing.gap_m, abs=1e-4)
        # ... and the sections are disjoint (the outline distance alone cannot see one inside the other)
        from matplotlib.path import Path as MplPath

        assert not MplPath(a).contains_points(b).any() and not MplPath(b).contains_points(a).any()
    # inverted: every element's trailing edge is higher than its leading edge (downforce)
    for s in secs:
        le, te = s[np.argmax(s[:, 0])], 0.5 * (s[0] + s[-1])
        assert te[1] > le[1]


# --- closed solids -----------------------------------------------------------------------------------

def test_parts_and_roles(car) -> None:
    roles = {n: r for n, (r, _) in car.items()}
    assert roles == {"body": "body", "front_wing": "aero", "rear_wing": "aero", "wheel_FL": "wheel_FL",
                     "wheel_FR": "wheel_FR", "wheel_RL": "wheel_RL", "wheel_RR": "wheel_RR"}


def test_every_part_closed_and_outward(car) -> None:
    for name, (_, m) in car.items():
        assert m.is_watertight, name
        assert m.is_winding_consistent, name
        assert m.volume > 0.0, name  # consistent winding + positive volume: normals point outward
        assert m.body_count == 1, name  # one solid per part (elements and endplates are joined)
        # no degenerate facet: ASCII STL keeps ~7 digits (1e-6 m at 2 m); edges > 1e-4 m survive it
        assert m.edges_unique_length.min() > 1e-4, name
        # manifold3d accepts it back as a valid 2-manifold without repair
        assert not _manifold(m).is_empty(), name


def test_parts_do_not_touch(car) -> None:
    ms = {n: _manifold(m) for n, (_, m) in car.items()}
    for a, b in itertools.combinations(ms, 2):
        assert (ms[a] ^ ms[b]).volume() == pytest.approx(0.0, abs=1e-12), (a, b)
        # 50 mm clear: at least two cells of the medium preset's finest level near every gap
        assert ms[a].min_gap(ms[b], 0.1) > 0.05, (a, b)


def test_face_count_for_coarse_snappy(car) -> None:
    # ~18k facets: snappyHexMesh's surface search is trivial at this size; 60k is a budget
    # (the old demo car had 1.2k), not a measurement
    assert sum(len(m.faces) for _, m in car.values()) < 60_000


def test_mirror_symmetric(car) -> None:
    from scipy.spatial import cKDTree

    swap = {"wheel_FL": "wheel_FR", "wheel_RL": "wheel_RR"}
    swap.update({v: k for k, v in swap.items()})
    for name, (_, m) in car.items():
        other = car[swap.get(name, name)][1]
        d, _ = cKDTree(other.vertices).query(m.vertices * np.array([1.0, -1.0, 1.0]))
        assert d.max() < 1e-12, name  # exact by construction (mirrored half)


# --- placement ----------------------------------------------------------------------------------------

def test_wheels_where_the_vehicle_puts_them(car) -> None:
    rw = VEH.loaded_radius_m
    for name, x, y in (("wheel_FL", 0.0, VEH.track_front_m / 2), ("wheel_FR", 0.0, -VEH.track_front_m / 2),
                       ("wheel_RL", -VEH.wheelbase_m, VEH.track_rear_m / 2),
                       ("wheel_RR", -VEH.wheelbase_m, -VEH.track_rear_m / 2)):
        m = car[name][1]
        lo, hi = m.bounds
        # manifold3d's cross-sections are single precision: 1e-6 m covers float32 round-off of 0.2 m
        assert 0.5 * (lo + hi) == pytest.approx([x, y, rw], abs=1e-6), name
        assert hi[1] - lo[1] == pytest.approx(TYRE_WIDTH_M, abs=1e-6), name
        assert 0.5 * (hi[0] - lo[0]) == pytest.approx(rw + SINK, abs=1e-6), name
        assert lo[2] == pytest.approx(-SINK, abs=1e-6), name
        # axisymmetric about the axle (y): the outermost profile point is at the tyre radius at every
        # azimuth; the spin axis is a principal axis of inertia
        r = np.hypot(m.vertices[:, 0] - x, m.vertices[:, 2] - rw)
        az = np.round(np.degrees(np.arctan2(m.vertices[:, 2] - rw, m.vertices[:, 0] - x)), 6)
        for a in np.unique(az):
            assert r[az == a].max() == pytest.approx(rw + SINK, abs=1e-6)
        ax = np.asarray(m.principal_inertia_vectors)
        assert max(abs(v[1]) for v in ax) == pytest.approx(1.0, abs=1e-9)


def _lowest_sprung_at(parts: dict[str, tuple[str, trimesh.Trimesh]], x: float) -> float:
    zs = []
    for role, m in parts.values():
        if role not in ("body", "aero"):
            continue
        sec = m.section(plane_origin=[x, 0.0, 0.0], plane_normal=[1.0, 0.0, 0.0])
        if sec is not None:
            zs.append(float(sec.vertices[:, 2].min()))
    return min(zs)


@pytest.mark.parametrize("hf, hr", [(0.035, 0.035), (0.030, 0.045), (0.050, 0.040)])
def test_design_ride_height_at_the_axle_planes(hf, hr) -> None:
    parts = build_demo_car(VEH, hf, hr, SINK)
    # the plane section at each axle plane: lowest sprung point = the design ride height (the car is
    # sheared onto the ride-height line exactly; 1e-9 m is round-off)
    assert _lowest_sprung_at(parts, 0.0) == pytest.approx(hf, abs=1e-9)
    assert _lowest_sprung_at(parts, -VEH.wheelbase_m) == pytest.approx(hr, abs=1e-9)
    # nothing sprung is below the ride-height line (the front wing's endplates sit on it), so the
    # lowest point is that line at one end of the car
    sprung = np.concatenate([m.vertices for r, m in parts.values() if r in ("body", "aero")])
    line = hf + (hr - hf) * (-sprung[:, 0] / VEH.wheelbase_m)
    assert (sprung[:, 2] - line).min() == pytest.approx(0.0, abs=1e-6)  # float32 sections: 1e-6 m


def test_fsae_envelope(car) -> None:
    """Formula SAE Rules 2026 V1.0 T.7.5-T.7.7 (see cfdsetup.democar)."""
    rw, L = VEH.loaded_radius_m + SINK, VEH.wheelbase_m
    tyre_front_x = rw  # the front tyres' fronts
    tyre_rear_x = -L - rw
    out_front = VEH.track_front_m / 2 + TYRE_WIDTH_M / 2
    in_rear = VEH.track_rear_m / 2 - TYRE_WIDTH_M / 2
    allv = np.concatenate([m.vertices for r, m in car.values() if r in ("body", "aero")])
    assert allv[:, 0].max() <= tyre_front_x + 0.700  # T.7.5
    assert allv[:, 0].min() >= tyre_rear_x - 0.250
    fw = car["front_wing"][1].vertices
    assert np.abs(fw[:, 1]).max() <= out_front  # T.7.6: within the outside of the front tyres
    assert fw[:, 2].max() <= 0.250  # T.7.7: forward of the front tyres, at most 250 mm high
    rear = car["rear_wing"][1].vertices
    assert np.abs(rear[:, 1]).max() <= in_rear  # T.7.6: rear aerodynamic zone, inside the rear tyres
    assert rear[:, 2].max() <= 1.200  # T.7.7
    body = car["body"][1].vertices
    assert np.abs(body[:, 1]).max() <= out_front  # between the axles: inside the tyres' outer faces
    # plausible sizes: front wing span 1.3 m, rear 0.92 m, rear wing top ~1.19 m (Formula Student
    # cars with a full package run 1.2-1.4 m front and 0.9-1.1 m rear spans)
    assert np.ptp(fw[:, 1]) == pytest.approx(1.304, abs=1e-9)
    assert np.ptp(rear[:, 1]) == pytest.approx(0.916, abs=1e-9)


def test_radiator_room_in_each_sidepod(car) -> None:
    body = _manifold(car["body"][1])
    for side, (lo, hi) in radiator_boxes(VEH, HF, HR).items():
        box = Manifold.cube(list(np.subtract(hi, lo))).translate(list(lo))
        assert (box ^ body).volume() == pytest.approx(0.0, abs=1e-12), side  # the box is free space
        # ... enclosed by the sidepod: a 5 mm rod from the box centre 0.3 m outward, inward, up and
        # down meets the body each time (the duct's walls), so the box is inside the duct
        c = 0.5 * (np.asarray(lo) + np.asarray(hi))
        for axis in (1, 2):
            for sign in (1.0, -1.0):
                size = np.full(3, 0.005)
                size[axis] = 0.3
                corner = c - 0.0025
                if sign < 0:
                    corner[axis] = c[axis] - 0.3
                rod = Manifold.cube(list(size)).translate(list(corner))
                assert (rod ^ body).volume() > 0.0, (side, axis, sign)


def test_byte_identical_stl_across_processes(car) -> None:
    def digest(parts) -> str:
        h = hashlib.sha256()
        for name in sorted(parts):
            h.update(trimesh.exchange.stl.export_stl(parts[name][1]))
        return h.hexdigest()

    code = ("import hashlib, trimesh; from cfdsetup.democar import build_demo_car; from vehdyn.vehicle import Vehicle;"
            f"p = build_demo_car(Vehicle.from_yaml({str(CASES / 'vehicles' / 'ets_table1.yaml')!r}), {HF}, {HR}, {SINK});"
            "h = hashlib.sha256(); [h.update(trimesh.exchange.stl.export_stl(p[n][1])) for n in sorted(p)];"
            "print(h.hexdigest())")
    other = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True).stdout.strip()
    assert digest(car) == digest(build_demo_car(VEH, HF, HR, SINK)) == other


def test_cached_build_is_not_shared(car) -> None:
    # build_demo_car caches the booleans; the meshes it returns are the caller's own
    first = build_demo_car(VEH, HF, HR, SINK)
    first["body"][1].vertices += 1.0
    first["wheel_FL"][1].vertices *= 2.0
    again = build_demo_car(VEH, HF, HR, SINK)
    for name in ("body", "wheel_FL"):
        assert np.array_equal(again[name][1].vertices, car[name][1].vertices), name


# --- slot refinement zones ---------------------------------------------------------------------------

def _throat(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Midpoint of the closest approach of two outlines, by brute force over finely resampled edges
    (independent of the zone code: every 0.2 mm along both outlines)."""
    def fine(p: np.ndarray) -> np.ndarray:
        q = np.roll(p, -1, axis=0)
        n = np.maximum(1, np.ceil(np.linalg.norm(q - p, axis=1) / 2e-4).astype(int))
        return np.concatenate([p0 + np.arange(k)[:, None] / k * (p1 - p0) for p0, p1, k in zip(p, q, n, strict=True)])
    fa, fb = fine(a), fine(b)
    d = np.linalg.norm(fa[:, None, :] - fb[None, :, :], axis=-1)
    i, j = np.unravel_index(np.argmin(d), d.shape)
    return 0.5 * (fa[i] + fb[j])


def _inside(m: trimesh.Trimesh, pts: np.ndarray) -> np.ndarray:
    """Point in closed mesh by the winding number (solid angles, van Oosterom & Strackee 1983): no ray library."""
    out = []
    for p in np.atleast_2d(pts):
        a, b, c = (m.vertices[m.faces[:, k]] - p for k in range(3))
        la, lb, lc = (np.linalg.norm(x, axis=1) for x in (a, b, c))
        num = np.einsum("ij,ij->i", a, np.cross(b, c))
        den = la * lb * lc + np.einsum("ij,ij->i", a, b) * lc + np.einsum("ij,ij->i", a, c) * lb \
            + np.einsum("ij,ij->i", b, c) * la
        out.append(abs(float(np.sum(2.0 * np.arctan2(num, den)))) > 2.0 * np.pi)  # 4 pi inside, 0 outside
    return np.array(out)


def test_slot_zones_cover_each_slot_and_follow_the_floor_line() -> None:
    from matplotlib.path import Path as MplPath

    from cfdsetup.democar import build_demo_slot_zones, slot_outlines

    zones = build_demo_slot_zones(VEH, 0.03, 0.045)  # unequal ride heights: the zones must shear like the wings
    parts = build_demo_car(VEH, 0.03, 0.045, SINK)
    # one zone per slot: the front wing's 3 elements have 2, the rear wing's 4 have 3
    assert sorted(zones) == ["slot_front_wing_1", "slot_front_wing_2", "slot_rear_wing_1", "slot_rear_wing_2",
                             "slot_rear_wing_3"]
    for wname, w in (("front_wing", FRONT_WING), ("rear_wing", REAR_WING)):
        secs = wing_sections(w)
        outlines = slot_outlines(w)
        wing_v = parts[wname][1].vertices
        for i, (a, b) in enumerate(itertools.pairwise(secs), start=1):
            part, zm = zones[f"slot_{wname}_{i}"]
            assert part == wname and zm.is_watertight and zm.volume > 0
            t = _throat(a, b)
            # the outline holds the throat with room for a few slot cells on each side of it
            assert MplPath(outlines[i - 1]).contains_point(t)
            o = outlines[i - 1]
            ab = np.roll(o, -1, axis=0) - o
            u = np.clip(((t - o) * ab).sum(1) / (ab * ab).sum(1), 0.0, 1.0)
            assert float(np.linalg.norm(o + u[:, None] * ab - t, axis=1).min()) > 0.4 * w.gap_m
            # in 3-D: the throat at mid flap span is inside the zone, lifted by the same floor line as the wing
            y = 0.5 * (max(w.flap_inner_y_m, 0.0) + w.endplate_y_m)
            # the floor line (ride height front 30 mm, rear 45 mm, linear between the axle planes) at the throat
            dz_wing = 0.03 + (0.045 - 0.03) * (-t[0] / VEH.wheelbase_m)
            p3 = np.array([[t[0], y, t[1] + dz_wing], [t[0], -y, t[1] + dz_wing]])
            # ... and the wing itself is there too (its prisms' vertices sit only at the span ends: x-z distance)
            assert float(np.linalg.norm(wing_v[:, [0, 2]] - p3[0, [0, 2]], axis=1).min()) < 2 * w.gap_m
            assert _inside(zm, p3).all(), (wname, i, p3)
            assert not _inside(zm, p3 + np.array([0.0, 0.0, 2.5 * w.gap_m])).any()  # and not far above it
            # spanwise: the zone ends at the endplates' inner faces and, for outboard flaps, at the flap's inner end
            assert float(zm.bounds[1, 1]) == pytest.approx(w.endplate_y_m, abs=1e-9)
            if w.flap_inner_y_m > 0:
                assert not _inside(zm, np.array([[t[0], 0.5 * w.flap_inner_y_m, t[1] + dz_wing]])).any()


def test_slot_zones_in_the_case_levels_and_pose(tmp_path) -> None:
    """Written cases: medium refines the zones at the wing level + 2, coarse has none; the zone STL is posed
    with its wing (its points keep their distances to the wing's posed vertices)."""
    from cfdsetup.case import prepare_case
    from cfdsetup.config import CaseConfig

    raw = {"name": "slots", "operating_point": {"radius_m": 8.125, "speed_m_s": 11.0, "direction": "left"},
           "vehicle": "vehicles/ets_table1.yaml", "mesh": {"preset": "medium"}, "solvers": ["openfoam"],
           "openfoam": {"formulation": "srf", "iterations": 10}}
    ctx = prepare_case(CaseConfig.from_mapping(raw, CASES))
    slots = {z.name: z for z in ctx.zones if z.name.startswith("slot_")}
    assert len(slots) == len(FRONT_WING.elements) - 1 + len(REAR_WING.elements) - 1 == 5
    fw = next(p for p in ctx.parts if p.name == "front_wing")
    assert {z.level for z in slots.values()} == {fw.level + 2}
    design = ctx.cad.zones["slot_front_wing_1"][1]
    posed = slots["slot_front_wing_1"].mesh
    dwing = ctx.design_parts["front_wing"][1].vertices
    d_design = np.linalg.norm(design.vertices[:5, None] - dwing[None, ::97], axis=-1)
    d_posed = np.linalg.norm(posed.vertices[:5, None] - fw.mesh.vertices[None, ::97], axis=-1)
    np.testing.assert_allclose(d_posed, d_design, atol=1e-9)  # a rigid motion with the wing
    raw["mesh"] = {"preset": "coarse"}
    assert not [z for z in prepare_case(CaseConfig.from_mapping(raw, CASES)).zones if z.name.startswith("slot_")]
    raw["mesh"] = {"preset": "coarse", "slot_level_increment": 1}
    from cfdsetup.config import MESH_PRESETS

    assert {z.level for z in prepare_case(CaseConfig.from_mapping(raw, CASES)).zones
            if z.name.startswith("slot_")} == {MESH_PRESETS["coarse"]["aero_level"] + 1}
    from vehdyn.errors import ConfigError

    for bad in (-1, 5, 1.5, True):
        raw["mesh"] = {"preset": "coarse", "slot_level_increment": bad}
        with pytest.raises(ConfigError, match=r"^mesh\.slot_level_increment = .*: must be an integer in \[0, 4\] "
                                              r"\(0: no slot zones\)$"):
            CaseConfig.from_mapping(raw, CASES)


def test_endplate_clip_lowers_only_the_endplates() -> None:
    # FRONT_WING's endplates are clipped 7 mm above the flaps (T.7.7's 250 mm); unclipped they stand the
    # outline margin (15 mm) above the highest element point. The elements are the same either way.
    top_elements = max(s[:, 1].max() for s in wing_sections(FRONT_WING))
    def z(w):
        return np.asarray(wing_solid(w).to_mesh().vert_properties)[:, 2]

    clipped, free = z(FRONT_WING), z(dataclasses.replace(FRONT_WING, endplate_top_z_m=None))
    assert clipped.max() == pytest.approx(FRONT_WING.endplate_top_z_m, abs=1e-6)  # float32 vertices
    assert free.max() == pytest.approx(top_elements + FRONT_WING.endplate_margin_m, abs=2e-4)  # round join facets
    assert clipped.min() == pytest.approx(free.min(), abs=1e-9)  # the bottom untouched (endplates on the line)
    assert FRONT_WING.endplate_top_z_m > top_elements  # the clip never cuts an element
