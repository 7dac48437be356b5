"""The computational domain: an annular sector ("donut") about the turn axis, parameterised by R.

Sized by arc length at the path radius: ``upstream_car_lengths`` ahead of the car's nose and
``downstream_car_lengths`` behind its tail, capped at ``max_angle_deg`` (the CSM paper's 240°). The
upstream length is honoured first: where the cap bites, the downstream length is shortened, and only
when even the upstream length does not fit is it cut (and reported; :attr:`Sector.capped`). Radial
half-width and height are fixed in metres. As R grows the sector tends to a straight tunnel of the
same size. The straight-line twin is the tunnel with its cornering case's arc lengths, so the two
share domain lengths, cell size and refinement.

Refinement: three nested wake zones that follow the curved path behind the car (closed annular
sector solids, written as STL for snappyHexMesh and STAR-CCM+), and a box around each wing and
wheel.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np
import trimesh
from numpy.typing import NDArray

from vehdyn.errors import GeometryError

from .config import DomainSpec

log = logging.getLogger(__name__)


@dataclass(frozen=True, slots=True)
class Sector:
    """Annular sector (or, when ``straight``, a box tunnel along y)."""

    straight: bool
    direction_sign: int  #: +1 left turn (car on +x), -1 right turn (car on -x)
    radius_m: float
    r_in_m: float
    r_out_m: float
    height_m: float
    theta_up_rad: float  #: angular extent ahead of the CG
    theta_down_rad: float  #: behind the CG
    length_up_m: float  #: straight: tunnel length ahead of the CG
    length_down_m: float
    half_width_m: float
    length_up_requested_m: float = math.nan  #: what the domain spec asked for (arc length at R, ahead of the CG)
    length_down_requested_m: float = math.nan
    grid_offset_m: float = 0.0  #: background grid shifted by this along and across the path (mesh-placement noise)

    @property
    def capped(self) -> str:
        """'' when the requested lengths fit; otherwise which length the angle cap shortened."""
        if self.straight or not math.isfinite(self.length_up_requested_m):
            return ""
        if self.length_up_m < self.length_up_requested_m - 1e-9:
            return "upstream"
        if self.length_down_m < self.length_down_requested_m - 1e-9:
            return "downstream"
        return ""

    @property
    def span_deg(self) -> float:
        return math.degrees(self.theta_up_rad + self.theta_down_rad)

    def theta_range(self) -> tuple[float, float]:
        """(theta_min, theta_max) [rad] in the lab, CCW from +x."""
        if self.direction_sign > 0:
            return -self.theta_down_rad, self.theta_up_rad
        return math.pi - self.theta_up_rad, math.pi + self.theta_down_rad

    def path_angle(self, arc_ahead_m: float) -> float:
        """Lab polar angle of the point on the path *arc_ahead_m* ahead of the CG (negative: behind)."""
        return self.direction_sign * arc_ahead_m / self.radius_m + (0.0 if self.direction_sign > 0 else math.pi)

    def contains(self, pts: NDArray[np.float64], tol: float = 1e-9) -> NDArray[np.bool_]:
        p = np.atleast_2d(pts)
        if self.straight:
            o = self.grid_offset_m
            return ((np.abs(p[:, 0] - o) <= self.half_width_m + tol) & (p[:, 1] >= -self.length_down_m + o - tol)
                    & (p[:, 1] <= self.length_up_m + o + tol) & (p[:, 2] >= -tol) & (p[:, 2] <= self.height_m + tol))
        r = np.hypot(p[:, 0], p[:, 1])
        th = np.arctan2(p[:, 1], p[:, 0])
        lo, hi = self.theta_range()
        th = np.where(th < lo - 1e-12, th + 2 * math.pi, th)
        return ((r >= self.r_in_m - tol) & (r <= self.r_out_m + tol) & (th >= lo - tol) & (th <= hi + tol)
                & (p[:, 2] >= -tol) & (p[:, 2] <= self.height_m + tol))


def build_sector(spec: DomainSpec, radius_m: float, direction_sign: int, car_length_m: float,
                 straight: bool = False, *, front_m: float = 0.0, rear_m: float = 0.0,
                 twin_radius_m: float | None = None, grid_offset_m: float = 0.0) -> Sector:
    """The domain for a turn of radius *radius_m* (or the straight tunnel).

    Parameters
    ----------
    spec : DomainSpec
        Lengths in car lengths, half-width, height [m], angle cap [deg].
    radius_m : float
        Path radius of the CG [m] (ignored when *straight*).
    direction_sign : int
        +1 left turn, -1 right turn.
    car_length_m : float
        The car length the spec's multiples refer to [m].
    straight : bool
        The straight tunnel.
    front_m, rear_m : float
        Arc length from the CG ground point forward to the car's nose and back to its tail [m]:
        the upstream length is measured from the nose, the downstream one from the tail.
    twin_radius_m : float, optional
        Straight tunnel only: the radius of the cornering case this is the twin of [m]. The tunnel
        then takes that sector's arc lengths (cap included), so both share domain lengths.
    grid_offset_m : float
        Shift of the background grid along and across the path [m] (the domain moves with it; half
        a cell measures mesh-placement noise).
    """
    up = spec.upstream_car_lengths * car_length_m + front_m
    down = spec.downstream_car_lengths * car_length_m + rear_m
    off = float(grid_offset_m)
    if straight:
        if twin_radius_m is not None and twin_radius_m > 0.0:
            twin = build_sector(spec, twin_radius_m, direction_sign, car_length_m, front_m=front_m, rear_m=rear_m)
            up, down = twin.length_up_m, twin.length_down_m
        return Sector(True, 1, 0.0, 0.0, 0.0, spec.height_m, 0.0, 0.0, up, down, spec.half_width_m,
                      length_up_requested_m=up, length_down_requested_m=down, grid_offset_m=off)
    cap = math.radians(spec.max_angle_deg)
    th_up, th_down = up / radius_m, down / radius_m
    if th_up + th_down > cap:
        # honour the upstream length; behind the car keep at least the tail plus one car length
        th_down_min = min(th_down, (rear_m + car_length_m) / radius_m)
        th_up = min(th_up, cap - th_down_min)
        th_down = cap - th_up
        what = "upstream" if th_up * radius_m < up - 1e-9 else "downstream"
        log.log(logging.WARNING if what == "upstream" else logging.INFO,
                "domain: the %g deg cap at R = %g m shortens the %s length: %.2f m ahead of the CG (asked %.2f m), "
                "%.2f m behind (asked %.2f m)", spec.max_angle_deg, radius_m, what, th_up * radius_m, up,
                th_down * radius_m, down)
    r_in = max(radius_m - spec.half_width_m, spec.min_inner_radius_fraction * radius_m) + off
    r_out = radius_m + spec.half_width_m + off
    # a positive offset moves the grid (and the domain) forward along the path by off
    sh = off / radius_m
    return Sector(False, direction_sign, radius_m, r_in, r_out, spec.height_m, th_up + sh, th_down - sh,
                  th_up * radius_m + off, th_down * radius_m - off, spec.half_width_m,
                  length_up_requested_m=up, length_down_requested_m=down, grid_offset_m=off)


def sector_solid(r1: float, r2: float, z0: float, z1: float, th0: float, th1: float,
                 max_step_rad: float = math.radians(2.0)) -> trimesh.Trimesh:
    """Closed annular-sector solid (watertight), theta from th0 to th1 (th0 < th1), radii r1 < r2."""
    n = max(2, int(math.ceil((th1 - th0) / max_step_rad)) + 1)
    th = np.linspace(th0, th1, n)
    ring = [(r1, z0), (r2, z0), (r2, z1), (r1, z1)]
    verts = []
    for t in th:
        c, s = math.cos(t), math.sin(t)
        for r, z in ring:
            verts.append((r * c, r * s, z))
    faces = []
    for i in range(n - 1):
        a, b = 4 * i, 4 * (i + 1)
        for k in range(4):
            k2 = (k + 1) % 4
            faces += [(a + k, a + k2, b + k2), (a + k, b + k2, b + k)]
    faces += [(0, 2, 1), (0, 3, 2)]
    e = 4 * (n - 1)
    faces += [(e, e + 1, e + 2), (e, e + 2, e + 3)]
    m = trimesh.Trimesh(vertices=np.array(verts), faces=np.array(faces), process=True)
    trimesh.repair.fix_normals(m)
    if not m.is_watertight:  # pragma: no cover - construction guarantees it
        raise GeometryError("internal: wake zone solid is not watertight")
    return m


@dataclass(frozen=True, slots=True)
class WakeZone:
    name: str
    level: int
    mesh: trimesh.Trimesh


def wake_zones(sector: Sector, car_length_m: float, car_width_m: float, car_height_m: float,
               levels: tuple[int, int, int]) -> list[WakeZone]:
    """Three nested zones along the path: (ahead, behind) in car lengths, half-width and height factors."""
    specs = (("wake_inner", 0.4, 1.6, 0.75, 1.25), ("wake_middle", 0.8, 4.0, 1.0, 1.7),
             ("wake_outer", 1.2, 8.0, 1.35, 2.4))
    zones = []
    for (name, ahead, behind, wf, hf), lev in zip(specs, levels, strict=True):
        a = min(ahead * car_length_m, 0.95 * sector.length_up_m)
        b = min(behind * car_length_m, 0.95 * sector.length_down_m)
        hw = wf * car_width_m
        z1 = min(hf * car_height_m, 0.9 * sector.height_m)
        if sector.straight:
            box = trimesh.creation.box(bounds=[[-hw, -b, -0.05], [hw, a, z1]])
            zones.append(WakeZone(name, lev, box))
            continue
        r1 = max(sector.radius_m - hw, sector.r_in_m + 0.02)
        r2 = min(sector.radius_m + hw, sector.r_out_m - 0.02)
        t_a, t_b = sector.path_angle(a), sector.path_angle(-b)
        zones.append(WakeZone(name, lev, sector_solid(r1, r2, -0.05, z1, min(t_a, t_b), max(t_a, t_b))))
    return zones


def block_mesh_layout(sector: Sector, cell_m: float) -> dict[str, object]:
    """Vertices, blocks (<= 60° each), arc edges and patches for blockMesh."""
    if sector.straight:
        hw, up, dn, h = sector.half_width_m, sector.length_up_m, sector.length_down_m, sector.height_m
        o = sector.grid_offset_m  # the grid (and the tunnel) shifted along (+y) and across (+x) the path
        v = [(-hw + o, -dn + o, 0), (hw + o, -dn + o, 0), (hw + o, up + o, 0), (-hw + o, up + o, 0),
             (-hw + o, -dn + o, h), (hw + o, -dn + o, h), (hw + o, up + o, h), (-hw + o, up + o, h)]
        n = (max(1, math.ceil(2 * hw / cell_m)), max(1, math.ceil((up + dn) / cell_m)), max(1, math.ceil(h / cell_m)))
        blocks = [((0, 1, 2, 3, 4, 5, 6, 7), n, (1.0, 1.0, 1.0))]
        patches = {"inlet": [(3, 7, 6, 2)], "outlet": [(0, 1, 5, 4)], "ground": [(0, 3, 2, 1)], "top": [(4, 5, 6, 7)],
                   "side_inner": [(0, 4, 7, 3)], "side_outer": [(1, 2, 6, 5)]}
        return {"vertices": v, "blocks": blocks, "arcs": [], "patches": patches}
    lo, hi = sector.theta_range()
    nb = max(1, math.ceil(math.degrees(hi - lo) / 60.0 - 1e-9))
    ths = np.linspace(lo, hi, nb + 1)
    r1, r2, h = sector.r_in_m, sector.r_out_m, sector.height_m
    verts: list[tuple[float, float, float]] = []
    for t in ths:
        c, s = math.cos(t), math.sin(t)
        verts += [(r1 * c, r1 * s, 0.0), (r2 * c, r2 * s, 0.0), (r1 * c, r1 * s, h), (r2 * c, r2 * s, h)]
    nr = max(1, math.ceil((r2 - r1) / cell_m))
    nz = max(1, math.ceil(h / cell_m))
    blocks, arcs = [], []
    pat: dict[str, list[tuple[int, int, int, int]]] = {"ground": [], "top": [], "side_inner": [], "side_outer": []}
    # The outlet takes zeroGradient velocity for outflow; in a rotating flow the Cartesian components
    # turn by the cell angle, so the error there is ~ U dtheta/2. Grade the outlet block so the last
    # cell's angle keeps it under OUTLET_ERROR of Omega R at the outer radius.
    # (from the unshifted outer radius: a grid offset must not change the cell counts or grading)
    dth_out = 2.0 * OUTLET_ERROR * sector.radius_m / (r2 - sector.grid_offset_m)
    out_block = 0 if sector.direction_sign > 0 else nb - 1
    for i in range(nb):
        a, b = 4 * i, 4 * (i + 1)
        span = ths[i + 1] - ths[i]
        nt = max(1, math.ceil(sector.radius_m * span / cell_m - 1e-9))  # (an exact multiple must not round up)
        grading = 1.0
        if i == out_block and span / nt > dth_out:
            nt, g = _graded(span, cell_m / sector.radius_m, dth_out)
            grading = g if sector.direction_sign > 0 else 1.0 / g
        # (r_in, th_a), (r_out, th_a), (r_out, th_b), (r_in, th_b) at z = 0 then z = h: right-handed
        blocks.append(((a, a + 1, b + 1, b, a + 2, a + 3, b + 3, b + 2), (nr, nt, nz), (1.0, grading, 1.0)))
        tm = 0.5 * (ths[i] + ths[i + 1])
        for (ia, ib, r, z) in ((a, b, r1, 0.0), (a + 1, b + 1, r2, 0.0), (a + 2, b + 2, r1, h), (a + 3, b + 3, r2, h)):
            arcs.append((ia, ib, (r * math.cos(tm), r * math.sin(tm), z)))
        pat["ground"].append((a, b, b + 1, a + 1))
        pat["top"].append((a + 2, a + 3, b + 3, b + 2))
        pat["side_inner"].append((a, a + 2, b + 2, b))
        pat["side_outer"].append((a + 1, b + 1, b + 3, a + 3))
    first = (0, 1, 3, 2)
    e = 4 * nb
    last = (e, e + 2, e + 3, e + 1)
    # the inlet is the face ahead of the car: theta max for a left turn, theta min for a right turn
    if sector.direction_sign > 0:
        pat["inlet"], pat["outlet"] = [last], [first]
    else:
        pat["inlet"], pat["outlet"] = [first], [last]
    return {"vertices": verts, "blocks": blocks, "arcs": arcs, "patches": pat}


OUTLET_ERROR = 0.004  #: bound on the outlet zeroGradient error, fraction of Omega R


def _graded(span: float, d_big: float, d_small: float) -> tuple[int, float]:
    """Cells and blockMesh expansion ratio (last/first) for a geometric progression that starts at
    d_small at the outlet face and whose largest cell is at most d_big (angles in rad) over *span*."""
    n0 = max(2, math.ceil(span / d_big))
    for n in range(n0, 100000):
        if d_small * n >= span:
            return n, 1.0
        lo, hi = 1.0 + 1e-12, 2.0
        while d_small * (hi**n - 1) / (hi - 1) < span:
            hi *= 2.0
        for _ in range(200):
            q = 0.5 * (lo + hi)
            if d_small * (q**n - 1) / (q - 1) > span:
                hi = q
            else:
                lo = q
        q = 0.5 * (lo + hi)
        if d_small * q ** (n - 1) <= d_big:
            return n, q ** (n - 1)
    raise GeometryError("internal: cannot grade the outlet block")


def location_in_mesh(sector: Sector) -> tuple[float, float, float]:
    """A point in the fluid well away from the car and any face (for snappyHexMesh)."""
    if sector.straight:
        o = sector.grid_offset_m
        return (0.613 * sector.half_width_m + 0.0123 + o, 0.5 * sector.length_up_m + 0.0171 + o,
                0.731 * sector.height_m + 0.0137)
    t = sector.path_angle(0.5 * sector.length_up_m) + 1.3e-4
    r = sector.radius_m + 0.61 * (sector.r_out_m - sector.radius_m) + 0.0123
    return (r * math.cos(t), r * math.sin(t), 0.731 * sector.height_m + 0.0137)


@dataclass(frozen=True, slots=True)
class GroundGap:
    """A refinement box between a low part and the ground, sized for a minimum number of cells."""

    part: str
    gap_m: float  #: lowest point of the part above the ground [m]
    level: int  #: refinement level of the box
    cell_m: float  #: cell size in the box [m]
    cells_in_gap: float  #: gap / cell size [-]
    box: dict[str, object]  #: snappyHexMesh / STAR box: name, min, max, level


def ground_gap_boxes(parts: list[tuple[str, str, NDArray[np.float64]]], background_cell_m: float, min_cells: int,
                     max_gap_m: float = 0.1, max_level: int = 8, body_level: int = 0,
                     min_levels: dict[str, int] | None = None) -> list[GroundGap]:
    """Refinement boxes that put at least *min_cells* cells into the gap under every low aero part (front wing),
    and a box at *body_level* under a low body part (the undertray; 0: none).

    Parameters
    ----------
    parts : list of (name, role, vertices)
        Posed parts in the lab frame; vertices (n, 3) [m], ground at z = 0.
    background_cell_m : float
        Background cell size [m]; level l has cells of background_cell_m / 2**l.
    min_cells : int
        Cells wanted across the gap between the part's lowest point and the ground [-].
    max_gap_m : float
        Only parts whose lowest point is below this are in ground effect [m].
    max_level : int
        Upper bound on the level (a part touching the ground must not blow the mesh up).
    body_level : int
        Level of the box under a body part (role ``body``: the undertray) [-]; 0 gives it no box. A fixed
        level, not a cell count: the floor is large (a count of 1 under the rolled coarse skidpad's 24 mm
        floor meant level 5, +72k cells and a failed checkMesh), and a fixed level gives a straight twin
        (35 mm, no roll) the same underbody mesh as its turn.
    min_levels : dict, optional
        {part: level} the box's level does not go below (a straight twin gets its turn's levels).
    Notes
    -----
    The box covers the part's footprint where it is within one gap height of its lowest point
    (a wing's main plane, an undertray's floor), padded by one gap on each side, from below the
    ground to the part's lowest point. The level is the smallest l with
    gap / (background_cell_m / 2**l) >= min_cells, capped at *max_level* (then the stated minimum is
    not met: ``cells_in_gap`` says what the box gives).
    """
    out: list[GroundGap] = []
    for name, role, v in parts:
        cells = min_cells if role == "aero" else 0
        if cells <= 0 and not (role == "body" and body_level > 0):
            continue
        zmin = float(v[:, 2].min())
        if not 0.0 < zmin < max_gap_m:
            continue
        low = v[v[:, 2] <= 2.0 * zmin]
        lo, hi = low[:, :2].min(axis=0) - zmin, low[:, :2].max(axis=0) + zmin
        level = (max(0, math.ceil(math.log2(background_cell_m * cells / zmin) - 1e-12)) if cells > 0
                 else body_level)
        level = min(max(level, (min_levels or {}).get(name, 0)), max_level)
        cell = background_cell_m / 2**level
        box = {"name": f"box_gap_{name}", "min": (float(lo[0]), float(lo[1]), -0.05),
               "max": (float(hi[0]), float(hi[1]), zmin), "level": level}
        out.append(GroundGap(name, zmin, level, cell, zmin / cell, box))
    return out
