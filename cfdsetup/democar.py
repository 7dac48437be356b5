"""csm's representative FSAE demo car (``geometry: demo``): closed solids built with manifold3d.

Design frame (the frame every part is given in): x forward, y left, z up, origin on the ground
below the centre of the front axle. The car is drawn in a *floor frame* whose z = 0 is the
ride-height line (the undertray's lower face, ``ride_height_front_m`` above the ground at the front
axle plane, ``ride_height_rear_m`` at the rear one) and sheared onto it, so the lowest sprung point
at each axle plane is exactly the design ride height. Wheels are placed directly: axle at the loaded
radius, tyre radius loaded radius plus ``sink_m`` (a contact patch snappyHexMesh can resolve).

Parts (names and roles are the interface the pose, the OpenFOAM and STAR writers and the previews use):

- ``body`` (role body): monocoque with a high nose, cockpit opening, driver's torso and helmet (no roll
  hoop: a sub-cell tube at every preset up to default), sidepods with a through-duct sized for a
  radiator core (:func:`radiator_boxes`), undertray (flat floor, rear diffuser: roof at 8 deg under a 12 deg
  top, with two strakes and two fences);
- ``front_wing`` (aero): three elements (NACA 6412 main, NACA 4412 flaps, full span, under the nose), two endplates;
- ``rear_wing`` (aero): four elements (NACA 8412 main, three NACA 4412 flaps), endplates 0.24 m below the main;
- ``wheel_FL`` ... ``wheel_RR``: axisymmetric tyre (rounded shoulders) on a 10 in rim with recessed
  wheel faces, 0.19 m wide (16x7.5-10).

The wings' 2-D sections (NACA elements stacked with set slots) and their slot outlines are
:mod:`cfdsetup.wingsections`; this module extrudes them. The wings have no mounts: every part is a
separate closed solid with a gap to every other part (no zero-thickness gap for snappyHexMesh; per-part
forces separable); pylons' forces are left out.

Envelope: Formula SAE Rules 2026 V1.0, T.7 (aerodynamic devices): at most 700 mm ahead of the front
tyres and 250 mm behind the rear tyres (T.7.5); forward of the front axle within the outside of the
front tyres, between the axles within the line joining the tyres' outer faces, behind the rear axle
within the inside of the rear tyres (T.7.6); at most 1.2 m high in the rear aerodynamic zone, 0.5 m
elsewhere and 0.25 m forward of the front tyres (T.7.7). ``tests/test_democar.py::test_fsae_envelope``
checks the car against these numbers.
"""

from __future__ import annotations

import functools
import math

import numpy as np
import trimesh
from manifold3d import CrossSection, JoinType, Manifold, OpType

from vehdyn.vehicle import Vehicle

from .wingsections import (
    SLOT_ZONE_MARGIN_M,
    Element,
    WingDesign,
    frozen_array,
    slot_outlines,
    wing_sections,
)

TYRE_WIDTH_M = 0.19  #: 16x7.5-10: 7.5 in section width
RIM_RADIUS_M = 0.127  #: 10 in rim
WHEEL_SEGMENTS = 72  #: facets round a wheel (5 deg)
RING_POINTS = 48  #: points per body cross-section
DIFFUSER_ANGLE_DEG = 8.0  #: diffuser roof (12 to session 15: its inner half separated at default, docs/validation.md)
DIFFUSER_SHELL_DEG = 12.0  #: the ramp's top, the fences and strakes (the car above as with the 12 deg roof)
DIFFUSER_KINK_X_M = -0.95  #: where the flat floor turns up into the diffuser (design frame, x from the front axle)
_UNION = OpType.Add


#: Each flap's leading edge is set near the flow leaving the element ahead (incidence + trailing-edge camber slope:
#: 6412 11.3 deg, 8412 15.0, 4412 7.6). Front flaps full span under the high nose (session 12); rear main an 8412
#: (6412 to session 13; FSAE's S1223 has ~8 % camber; a front 8412 puts the flaps 48 mm under the nose). See docs/validation.md.
FRONT_WING = WingDesign(
    elements=(Element(naca="6412", chord_m=0.30, incidence_deg=5.0),
              Element(naca="4412", chord_m=0.14, incidence_deg=25.0),
              Element(naca="4412", chord_m=0.09, incidence_deg=42.0)),
    le_x_m=0.88, bottom_z_m=0.010, gap_m=0.012, overlap_m=0.015, half_span_m=0.645, flap_inner_y_m=0.0,
    endplate_y_m=0.640, endplate_t_m=0.012, endplate_margin_m=0.015, endplate_bottom_z_m=0.0, endplate_top_z_m=0.212)
#: Rear wing: 0.45 m main, every element +2 deg, 40 mm lower (session 12); endplates down to 0.45 m (session 14).
REAR_WING = WingDesign(
    elements=(Element(naca="8412", chord_m=0.45, incidence_deg=7.0),
              Element(naca="4412", chord_m=0.22, incidence_deg=29.0),
              Element(naca="4412", chord_m=0.16, incidence_deg=48.0),
              Element(naca="4412", chord_m=0.12, incidence_deg=66.0)),
    le_x_m=-1.208, bottom_z_m=0.690, gap_m=0.012, overlap_m=0.015, half_span_m=0.455, flap_inner_y_m=0.0,
    endplate_y_m=0.446, endplate_t_m=0.012, endplate_margin_m=0.015, endplate_bottom_z_m=0.45)


# --- 3-D helpers -------------------------------------------------------------------------------------

def _extrude_y(poly_xz: np.ndarray, y0: float, y1: float) -> Manifold:
    """Prism of an (x, z) outline between y0 < y1."""
    m = Manifold.extrude(CrossSection([poly_xz]), y1 - y0)  # along +Z
    return m.rotate([90.0, 0.0, 0.0]).translate([0.0, y1, 0.0])  # (X, Y, Z) -> (X, -Z, Y), then y in [y0, y1]


def _ring(x: float, yc: float, half_w: float, z_lo: float, z_hi: float, n: int = RING_POINTS,
          power: float = 4.0) -> np.ndarray:
    """Superellipse cross-section (|dy/a|^p + |dz/b|^p = 1) at station x: (n, 3) points."""
    t = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    c, s = np.cos(t), np.sin(t)
    c[np.abs(c) < 1e-12] = 0.0  # points on the symmetry plane exactly on it (mirror-exact rings)
    s[np.abs(s) < 1e-12] = 0.0
    e = 2.0 / power
    zc, hh = 0.5 * (z_lo + z_hi), 0.5 * (z_hi - z_lo)
    y = yc + half_w * np.sign(c) * np.abs(c) ** e
    z = zc + hh * np.sign(s) * np.abs(s) ** e
    return np.stack([np.full(n, x), y, z], axis=1)


def _hull(rings: list[np.ndarray]) -> Manifold:
    return Manifold.hull_points(np.concatenate(rings))


def _union(parts: list[Manifold]) -> Manifold:
    return Manifold.batch_boolean(parts, _UNION)


def _arrays(m: Manifold) -> tuple[np.ndarray, np.ndarray]:
    mesh = m.to_mesh64()
    return (np.asarray(mesh.vert_properties, dtype=np.float64)[:, :3].copy(),
            np.asarray(mesh.tri_verts, dtype=np.int64).copy())


def _mirror_exact(m: Manifold) -> trimesh.Trimesh:
    """A solid symmetric about y = 0 as a mesh whose vertex set is exactly mirror-symmetric.

    Booleans triangulate the two sides differently; here the left half (y >= 0) is kept, its cut
    face dropped, and the half mirrored onto the right and stitched along the seam vertices, which
    both halves share exactly.
    """
    v, f = _arrays(m.trim_by_plane([0.0, 1.0, 0.0], 0.0))
    v[np.abs(v[:, 1]) < 1e-12, 1] = 0.0
    seam = v[:, 1] == 0.0
    f = f[~seam[f].all(axis=1)]  # the cut face (all its vertices on the plane)
    n = len(v)
    extra = np.flatnonzero(~seam)
    remap = np.arange(n)
    remap[extra] = n + np.arange(len(extra))
    vm = v[extra] * np.array([1.0, -1.0, 1.0])
    fm = remap[f][:, ::-1]  # mirrored: winding reversed to keep the normals outward
    return trimesh.Trimesh(vertices=np.concatenate([v, vm]), faces=np.concatenate([f, fm]), process=False)


def _mirror_y(m: Manifold) -> Manifold:
    return m.mirror([0.0, 1.0, 0.0])


def _symmetric(half: Manifold) -> Manifold:
    """The union of a left-side feature and its mirror image."""
    return _union([half, _mirror_y(half)])


# --- the parts ---------------------------------------------------------------------------------------

def wing_solid(w: WingDesign) -> Manifold:
    """Elements and endplates of one wing as one closed solid (floor frame)."""
    secs = wing_sections(w)
    solids = [_extrude_y(secs[0], -w.half_span_m, w.half_span_m)]
    for s in secs[1:]:
        # two mirrored halves also at full span: _mirror_exact would cut one extrusion through y = 0 across its
        # facets' diagonals (0.07 mm edges at a small flap's trailing edge)
        solids.append(_symmetric(_extrude_y(s, w.flap_inner_y_m, w.half_span_m)))
    outline = (CrossSection([np.concatenate(secs)]).hull().offset(w.endplate_margin_m, JoinType.Round, 2.0, 16)
               .simplify(1e-3))  # drop the dense leading-edge points: no sliver facets
    if w.endplate_bottom_z_m is not None:
        pts = np.asarray(outline.to_polygons()[0])
        pts[:, 1] = np.maximum(pts[:, 1], w.endplate_bottom_z_m)
        lo = pts.copy()
        lo[:, 1] = w.endplate_bottom_z_m
        outline = CrossSection([np.concatenate([pts, lo])]).hull()
    if w.endplate_top_z_m is not None:
        pts = np.asarray(outline.to_polygons()[0])
        pts[:, 1] = np.minimum(pts[:, 1], w.endplate_top_z_m)
        outline = CrossSection([pts]).hull()
    plate = Manifold.extrude(outline, w.endplate_t_m).rotate([90.0, 0.0, 0.0]).translate(
        [0.0, w.endplate_y_m + w.endplate_t_m, 0.0])
    solids += [plate, _mirror_y(plate)]
    return _union(solids)


def slot_zone_solids(w: WingDesign) -> list[Manifold]:
    """One closed solid per slot of *w*: its outline (:func:`slot_outlines`) over the flap's span, up to the
    endplates' inner faces (floor frame)."""
    y1 = w.endplate_y_m
    out = []
    for outline in slot_outlines(w):
        if w.flap_inner_y_m > 0.0:
            y0 = w.flap_inner_y_m - SLOT_ZONE_MARGIN_M
            out.append(_symmetric(_extrude_y(outline, y0, y1)))
        else:
            out.append(_extrude_y(outline, -y1, y1))
    return out


def body_solid(wheelbase_m: float) -> Manifold:
    """Monocoque, nose, cockpit with driver, ducted sidepods and undertray (floor frame)."""
    L = wheelbase_m
    x_rear = -L - 0.20
    # high nose, its own hull (the monocoque's would cut the corner under it): the front wing's flaps pass 50 mm
    # below; its last ring 20 mm inside the monocoque, whose front ring is 10 mm lower (no shared faces)
    nose = _hull([_ring(0.66, 0.0, 0.06, 0.265, 0.35), _ring(0.28, 0.0, 0.135, 0.255, 0.42)])
    mono = nose + _hull([_ring(0.30, 0.0, 0.14, 0.245, 0.43), _ring(0.15, 0.0, 0.20, 0.005, 0.44),
                         _ring(-0.20, 0.0, 0.27, 0.005, 0.52), _ring(-0.60, 0.0, 0.29, 0.005, 0.58),
                         _ring(-1.05, 0.0, 0.29, 0.005, 0.62), _ring(-L + 0.075, 0.0, 0.24, 0.10, 0.55),
                         _ring(x_rear, 0.0, 0.16, 0.16, 0.42)])
    cockpit = _hull([_ring(-0.30, 0.0, 0.16, 0.40, 1.0), _ring(-0.55, 0.0, 0.22, 0.40, 1.0),
                     _ring(-0.97, 0.0, 0.22, 0.40, 1.0)])
    torso = _hull([_ring(-0.72, 0.0, 0.19, 0.35, 0.66), _ring(-0.95, 0.0, 0.19, 0.35, 0.66)])
    # half a facet turned: no cylinder vertex on the symmetry plane, where the torso's edges run
    neck = Manifold.cylinder(0.20, 0.06, 0.06, 24).rotate([0.0, 0.0, 7.5]).translate([-0.84, 0.0, 0.62])
    helmet = Manifold.sphere(0.135, 32).scale([1.1, 1.0, 1.0]).translate([-0.82, 0.0, 0.86])
    # no main roll hoop: a 40 mm tube is sub-cell up to default (20 mm body cells) and its prism layers blew the
    # coarse skidpad up (|Urel| 372 m/s, 2026-12-15); a team's CAD with a hoop wants its own part and level
    pod = _hull([_ring(-0.32, 0.40, 0.16, 0.005, 0.40), _ring(-0.75, 0.405, 0.165, 0.005, 0.44),
                 _ring(-1.22, 0.36, 0.12, 0.06, 0.32)])
    duct = _hull([_ring(-0.20, 0.425, 0.095, 0.06, 0.35, power=8.0), _ring(-0.80, 0.425, 0.095, 0.06, 0.35, power=8.0),
                  _ring(-1.35, 0.35, 0.05, 0.12, 0.25, power=8.0)])
    # undertray: one flat plate (keel plank under the nose, floor under the sidepods), then the diffuser ramp
    # with two fences and two strakes a side; junctions staggered by >= 10 mm (no sliver triangles from unions)
    t = 0.012
    x0, x1 = DIFFUSER_KINK_X_M, x_rear - 0.08
    xe = x0 - 0.01  # the plate ends 10 mm behind the ramp's start (inside it)
    plan = (CrossSection.square([0.17 - xe, 0.50]).translate([xe, -0.25])  # keel: x in [xe, 0.17]
            + CrossSection.square([-0.30 - xe, 1.20]).translate([xe, -0.60])  # floor: x in [xe, -0.30]
            # ledges outboard of the diffuser to 60 mm short of the rear tyres: 3 mm into the ramp and fences,
            # 10 mm inside the floor's edge (no shared faces)
            + CrossSection.square([x0 + 1.30, 0.193]).translate([-1.30, 0.397])
            + CrossSection.square([x0 + 1.30, 0.193]).translate([-1.30, -0.59]))
    plate = Manifold.extrude(plan, t)
    rise, roof = ((x0 - x1) * math.tan(math.radians(a)) for a in (DIFFUSER_SHELL_DEG, DIFFUSER_ANGLE_DEG))
    ramp = _extrude_y(np.array([[x0, 0.0], [x1, roof], [x1, rise + 0.015], [x0, 0.015]])[::-1], -0.40, 0.40)
    xf = x0 - 0.03  # fences and strakes start just behind the ramp's kink, clear of the plate
    zf = (x0 - xf) * math.tan(math.radians(DIFFUSER_SHELL_DEG))
    fence_xz = np.array([[xf, 0.0], [x1, 0.0], [x1, rise + 0.04], [xf, zf + 0.03]])[::-1]
    fences = _extrude_y(fence_xz, 0.394, 0.406)
    strakes = _extrude_y(fence_xz, 0.155, 0.165)
    left = _union([pod - duct, fences, strakes])
    body = _union([mono - cockpit, torso, neck, helmet, plate, ramp, left, _mirror_y(left)])
    return body - _union([duct, _mirror_y(duct)])


def radiator_boxes(veh: Vehicle, ride_height_front_m: float = 0.035,
                   ride_height_rear_m: float = 0.035) -> dict[str, tuple[tuple[float, ...], tuple[float, ...]]]:
    """Space kept free for a radiator core in each sidepod duct, {side: (min xyz, max xyz)} [m], design frame.

    The duct's full section (0.19 m wide, 0.29 m high) runs from the inlet to x = -0.80 m; the box
    is 0.10 m deep there, with 10 mm clear of the duct walls.
    """
    boxes = {}
    for side, s in (("left", 1.0), ("right", -1.0)):
        lo = np.array([-0.66, 0.34 if s > 0 else -0.51, 0.08])
        hi = np.array([-0.56, 0.51 if s > 0 else -0.34, 0.33])
        # shear like the body: z += floor line at the box's x (the box is short: its mid-x)
        dz = floor_z(0.5 * (lo[0] + hi[0]), veh.wheelbase_m, ride_height_front_m, ride_height_rear_m)
        boxes[side] = (tuple(float(v) for v in lo + [0, 0, dz]), tuple(float(v) for v in hi + [0, 0, dz]))
    return boxes


#: the demo car's radiator cores: a typical FSAE core thickness along the flow [m]
DEMO_CORE_THICKNESS_M = 0.040


def demo_radiator_cores(veh: Vehicle, ride_height_front_m: float = 0.035,
                        ride_height_rear_m: float = 0.035) -> dict[str, tuple[str, trimesh.Trimesh]]:
    """A radiator core in each sidepod duct, {name: ("radiator", box)} [m], design frame.

    Each core is DEMO_CORE_THICKNESS_M thick along x, centred in :func:`radiator_boxes`' space and as
    wide and high as it (10 mm clear of the duct walls: a small bypass a real installation seals).
    """
    out = {}
    for side, (lo, hi) in radiator_boxes(veh, ride_height_front_m, ride_height_rear_m).items():
        xc = 0.5 * (lo[0] + hi[0])
        ext = (DEMO_CORE_THICKNESS_M, hi[1] - lo[1], hi[2] - lo[2])
        core = trimesh.creation.box(extents=ext)
        core.apply_translation((xc, 0.5 * (lo[1] + hi[1]), 0.5 * (lo[2] + hi[2])))
        out[f"radiator_{side[0].upper()}"] = ("radiator", core)
    return out


def floor_z(x: float | np.ndarray, wheelbase_m: float, hf: float, hr: float) -> float | np.ndarray:
    """Ride-height line: hf at the front axle plane (x = 0), hr at the rear one (x = -wheelbase)."""
    return hf + (hr - hf) * (-x / wheelbase_m)


def wheel_solid(radius_m: float, width_m: float = TYRE_WIDTH_M, rim_radius_m: float = RIM_RADIUS_M) -> Manifold:
    """Axisymmetric wheel about the z axis, centred at the origin: tyre with rounded shoulders, wheel
    faces recessed 40 mm inside the tyre's sidewalls."""
    h = 0.5 * width_m
    rs = 0.03  # shoulder radius
    a_hub = h - 0.04
    ang = np.linspace(-0.5 * np.pi, 0.0, 7)
    shoulder_lo = np.stack([radius_m - rs + rs * np.cos(ang), -h + rs + rs * np.sin(ang)], axis=1)
    half = np.concatenate([[[0.0, -a_hub], [rim_radius_m - 0.015, -a_hub], [rim_radius_m, -h + 0.006]],
                           shoulder_lo])
    top = half[::-1] * np.array([1.0, -1.0])
    prof = np.concatenate([half, top])
    m = Manifold.revolve(CrossSection([prof]), WHEEL_SEGMENTS)
    return m


def build_demo_car(veh: Vehicle, ride_height_front_m: float = 0.035, ride_height_rear_m: float = 0.035,
                   sink_m: float = 0.01) -> dict[str, tuple[str, trimesh.Trimesh]]:
    """The demo car's parts {name: (role, mesh)} in the design frame [m], sized from *veh*.

    Parameters
    ----------
    veh : Vehicle
        Wheelbase, tracks and loaded radius place the wheels; the body and wings are fixed shapes.
    ride_height_front_m, ride_height_rear_m : float
        Design ride heights [m]: the lowest sprung point at the front / rear axle plane.
    sink_m : float
        The tyres' radius exceeds the loaded radius by this [m] (they cut into the ground).

    Returns
    -------
    dict
        {name: (role, closed trimesh)}: ``body``, ``front_wing``, ``rear_wing``, ``wheel_FL`` ...
    """
    L = veh.wheelbase_m
    parts: dict[str, tuple[str, trimesh.Trimesh]] = {}
    for name, (role, v0, f) in _sprung_meshes(L).items():
        v = v0.copy()
        v[:, 2] += floor_z(v[:, 0], L, ride_height_front_m, ride_height_rear_m)  # shear onto the ride-height line
        parts[name] = (role, trimesh.Trimesh(vertices=v, faces=f.copy(), process=False))
    rw = veh.loaded_radius_m
    wv, wf = _wheel_mesh(rw + sink_m)
    for name, x, y in (("wheel_FL", 0.0, veh.track_front_m / 2), ("wheel_FR", 0.0, -veh.track_front_m / 2),
                       ("wheel_RL", -L, veh.track_rear_m / 2), ("wheel_RR", -L, -veh.track_rear_m / 2)):
        parts[name] = (name, trimesh.Trimesh(vertices=wv + np.array([x, y, rw]), faces=wf.copy(), process=False))
    return parts


def build_demo_slot_zones(veh: Vehicle, ride_height_front_m: float = 0.035,
                          ride_height_rear_m: float = 0.035) -> dict[str, tuple[str, trimesh.Trimesh]]:
    """Refinement zones round the demo wings' slots, {name: (part, closed mesh)} in the design frame [m].

    Sheared onto the ride-height line like the wings (:func:`build_demo_car`); named
    ``slot_<part>_<i>`` (slot i between element i and i + 1). They are refinement regions, not walls:
    the case poses each with its part and refines inside it (``mesh.slot_level_increment``).
    """
    out: dict[str, tuple[str, trimesh.Trimesh]] = {}
    for name, (part, v0, f) in _slot_meshes().items():
        v = v0.copy()
        v[:, 2] += floor_z(v[:, 0], veh.wheelbase_m, ride_height_front_m, ride_height_rear_m)
        out[name] = (part, trimesh.Trimesh(vertices=v, faces=f.copy(), process=False))
    return out


@functools.lru_cache(maxsize=1)
def _slot_meshes() -> dict[str, tuple[str, np.ndarray, np.ndarray]]:
    """The slot zones in the floor frame, {name: (part, vertices, faces)} (read-only; cached: every case
    of a sweep asks for the same zones)."""
    out = {}
    for part, w in (("front_wing", FRONT_WING), ("rear_wing", REAR_WING)):
        for i, solid in enumerate(slot_zone_solids(w), start=1):
            v, f = _arrays(solid)
            out[f"slot_{part}_{i}"] = (part, frozen_array(v), frozen_array(f))
    return out


@functools.lru_cache(maxsize=4)
def _sprung_meshes(wheelbase_m: float) -> dict[str, tuple[str, np.ndarray, np.ndarray]]:
    """Body and wings in the floor frame, {name: (role, vertices, faces)} (read-only arrays).

    Cached: the booleans take ~1 s and a sweep builds the same car for every case.
    """
    solids = {"body": ("body", body_solid(wheelbase_m)), "front_wing": ("aero", wing_solid(FRONT_WING)),
              "rear_wing": ("aero", wing_solid(REAR_WING))}
    out = {}
    for name, (role, solid) in solids.items():
        m = _mirror_exact(solid)
        out[name] = (role, frozen_array(np.asarray(m.vertices, dtype=np.float64)), frozen_array(np.asarray(m.faces)))
    return out


@functools.lru_cache(maxsize=4)
def _wheel_mesh(radius_m: float) -> tuple[np.ndarray, np.ndarray]:
    """A wheel about the y axis centred at the origin (read-only vertices, faces); cached."""
    v, f = _arrays(wheel_solid(radius_m).rotate([90.0, 0.0, 0.0]))  # axis z -> y
    return frozen_array(v), frozen_array(f)
