"""Pose the car's parts in the laboratory frame, as the CSM paper does with coordinate systems.

Laboratory frame: origin at the turn centre, z up (the turn axis). Left turn: Ω = +V/R about +z,
CG ground point at (+R, 0, 0), path tangent +y. Right turn: the mirror image, CG at (-R, 0, 0),
Ω = -V/R about +z, path tangent +y. Straight case: CG at the origin, heading +y.

The parts come in the design frame (x forward, y left, z up, origin on the ground below the
front-axle centre). The pose is a sequence of elementary operations, each a rotation about an
axis through the origin of a named coordinate system (the paper's) or a translation:

1. ``Ride_Height``: pitch and heave of the sprung parts from the design to the target front/rear
   ride heights (rotation about the lateral axis through the rear-axle ground point, then a lift).
2. ``Roll_Centre``: roll of the sprung parts by φ about the longitudinal axis through the roll
   centre below the rear axle (leaning out of the turn).
3. ``Steer_FL`` / ``Steer_FR``: each front wheel about the vertical through its centre by its
   road-wheel angle (also the wheel's rolling-axis system).
4. ``Place``: orient the car along the path tangent and put the CG ground point at distance R.
5. ``CG``: yaw of the whole car by the sideslip β about the vertical through the CG.

OpenFOAM receives parts transformed by the composed 4x4 matrices; the STAR-CCM+ macro replays the
same operation list with ``rotateParts``/``translateParts``. ``Rear_Axle`` is the rear wheels'
rolling-axis system.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from vehdyn.steady import SteadyState
from vehdyn.vehicle import Vehicle

from .config import SPRUNG_ROLES, WHEEL_ROLES

if TYPE_CHECKING:  # pragma: no cover - typing only
    from .cad import WheelGeometry

Mat = NDArray[np.float64]


def rotation(axis: Any, angle_rad: float, point: Any = (0.0, 0.0, 0.0)) -> Mat:
    """4x4 rotation by *angle_rad* (right hand) about *axis* through *point*."""
    a = np.asarray(axis, dtype=float)
    a = a / np.linalg.norm(a)
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    x, y, z = a
    r = np.array([[c + x * x * (1 - c), x * y * (1 - c) - z * s, x * z * (1 - c) + y * s],
                  [y * x * (1 - c) + z * s, c + y * y * (1 - c), y * z * (1 - c) - x * s],
                  [z * x * (1 - c) - y * s, z * y * (1 - c) + x * s, c + z * z * (1 - c)]])
    p = np.asarray(point, dtype=float)
    m = np.eye(4)
    m[:3, :3] = r
    m[:3, 3] = p - r @ p
    return m


def translation(v: Any) -> Mat:
    m = np.eye(4)
    m[:3, 3] = np.asarray(v, dtype=float)
    return m


@dataclass(frozen=True, slots=True)
class Operation:
    """One elementary pose step: ``rotate`` about ``axis`` through ``point`` or ``translate`` by ``vector``."""

    kind: str  #: "rotate" | "translate"
    cs: str  #: name of the coordinate system (the paper's)
    parts: tuple[str, ...]
    axis: tuple[float, float, float] = (0.0, 0.0, 1.0)
    point: tuple[float, float, float] = (0.0, 0.0, 0.0)
    angle_rad: float = 0.0
    vector: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def matrix(self) -> Mat:
        if self.kind == "rotate":
            return rotation(self.axis, self.angle_rad, self.point)
        return translation(self.vector)


@dataclass(frozen=True, slots=True)
class WheelBC:
    """Spin of one wheel relative to the car (the rotating frame): Ω_w = omega_rad_s · axis."""

    name: str
    role: str
    origin_m: tuple[float, float, float]
    axis: tuple[float, float, float]
    omega_rad_s: float
    rolling_radius_m: float = 0.0  #: centre height above the ground in the design frame (0: not recorded)
    width_m: float = 0.0  #: tyre width (0: not recorded)


@dataclass(frozen=True, slots=True)
class Pose:
    operations: tuple[Operation, ...]
    matrices: dict[str, Mat]
    wheels: tuple[WheelBC, ...]
    reference_point_m: tuple[float, float, float]  #: CG ground point in the lab
    heading: tuple[float, float, float]  #: car x-axis in the lab (after yaw)
    path_tangent: tuple[float, float, float]
    to_centre: tuple[float, float, float]  #: unit vector from the CG toward the turn centre (straight: toward the twin turn's centre)
    omega_z_rad_s: float  #: signed yaw rate about +z (0 for a straight case)
    coordinate_systems: dict[str, tuple[float, float, float]] = field(default_factory=dict)


def _t3(v: Any) -> tuple[float, float, float]:
    a = np.asarray(v, dtype=float).ravel()
    return (float(a[0]), float(a[1]), float(a[2]))


def compute_pose(veh: Vehicle, st: SteadyState | None, part_roles: dict[str, str], *,
                 ride_height_front_m: float, ride_height_rear_m: float, design_ride_height_front_m: float,
                 design_ride_height_rear_m: float, roll_centre_height_m: float, straight: bool = False,
                 speed_m_s: float | None = None, extra_yaw_rad: float = 0.0, extra_roll_rad: float = 0.0,
                 extra_steer_rad: float = 0.0, wheels: Mapping[str, WheelGeometry] | None = None,
                 wheel_width_m: float = 0.19, twin_direction_sign: int = 1, pose_as_turn: bool = False) -> Pose:
    """The operation list and the composed matrices for every part (design frame -> lab frame).

    *wheels* (by role, design frame), when given, are the wheels measured from the CAD: the steer
    pivots, the spin origins and axes and the rolling radii (centre heights) come from them. Without
    them (an empty domain) the vehicle YAML's wheelbase, tracks and loaded radius place the wheels.

    *twin_direction_sign* (straight case only): +1 twin of a left turn, -1 of a right turn. The twin's
    "toward the centre" is then the side the turn's centre is on (the car's left for a left turn), so
    side forces and yaw moments of the twin and the turn share one sign convention; extra roll, steer and
    yaw turn the same way as in the turn.

    *pose_as_turn* (straight case only, *st* the turn's state): the straight car posed as in its turn,
    with the turn's roll, steer angles (inner, outer) and sideslip, but R = 0 and Omega = 0: a straight
    case that differs from its turn by the rotating frame alone (the path's curvature), not by the pose.
    """
    L = veh.wheelbase_m
    a = veh.cg_to_front_m
    rw = veh.loaded_radius_m
    sprung = tuple(n for n, r in part_roles.items() if r in SPRUNG_ROLES)
    everything = tuple(part_roles)
    by_role = {r: n for n, r in part_roles.items()}

    def centre_design(role: str) -> NDArray[np.float64]:
        if wheels is not None and role in wheels:
            return np.asarray(wheels[role].centre_m, dtype=float)
        x0 = 0.0 if role in ("wheel_FL", "wheel_FR") else -L
        tr = veh.track_front_m if role in ("wheel_FL", "wheel_FR") else veh.track_rear_m
        return np.array([x0, tr / 2 * (1 if role[-1] == "L" else -1), rw])
    if pose_as_turn and (not straight or st is None):
        raise ValueError("pose_as_turn: a straight case with its turn's steady state")
    if straight:
        s = 1 if twin_direction_sign >= 0 else -1
        R = 0.0
        beta = roll = 0.0
        d_fl = d_fr = 0.0
        if pose_as_turn:
            assert st is not None
            beta, roll = float(st["sideslip_rad"]), float(st["roll_rad"])
            d_in, d_out = float(st["steer_inner_rad"]), float(st["steer_outer_rad"])
            d_fl, d_fr = (d_in, d_out) if s > 0 else (d_out, d_in)
        om = 0.0
        v = float(speed_m_s if speed_m_s is not None else (st["speed_m_s"] if st else 0.0))
    else:
        assert st is not None
        s = 1 if st.direction == "left" else -1
        R = float(st["radius_m"])
        beta = float(st["sideslip_rad"])
        roll = float(st["roll_rad"])
        d_in, d_out = float(st["steer_inner_rad"]), float(st["steer_outer_rad"])
        d_fl, d_fr = (d_in, d_out) if s > 0 else (d_out, d_in)
        om = s * float(st["speed_m_s"]) / R
        v = float(st["speed_m_s"])
    roll += extra_roll_rad
    d_fl += extra_steer_rad
    d_fr += extra_steer_rad
    beta += extra_yaw_rad
    ops: list[Operation] = []
    cs: dict[str, tuple[float, float, float]] = {}
    # 1. ride height: pitch about the rear-axle ground point, then heave
    dh_f = ride_height_front_m - design_ride_height_front_m
    dh_r = ride_height_rear_m - design_ride_height_rear_m
    pitch = math.atan2(dh_f - dh_r, L)  # > 0: nose up
    cs["Rear_Axle"] = (-L, 0.0, 0.0)
    if pitch != 0.0:
        ops.append(Operation("rotate", "Rear_Axle", sprung, axis=(0.0, 1.0, 0.0), point=(-L, 0.0, 0.0), angle_rad=-pitch))
    if dh_r != 0.0:
        ops.append(Operation("translate", "Ride_Height", sprung, vector=(0.0, 0.0, dh_r)))
    # 2. roll about the roll axis through the roll centre below the rear axle
    rc = (-L, 0.0, roll_centre_height_m + dh_r)
    cs["Roll_Centre"] = rc
    if roll != 0.0:
        ops.append(Operation("rotate", "Roll_Centre", sprung, axis=(1.0, 0.0, 0.0), point=rc, angle_rad=s * roll))
    # 3. steer the front wheels about their own vertical axes
    for role, ang in (("wheel_FL", d_fl), ("wheel_FR", d_fr)):
        if role not in by_role:  # an empty domain (no car)
            continue
        name = by_role[role]
        c = _t3(centre_design(role))
        cs[f"Steer_{role[-2:]}"] = c
        if ang != 0.0:
            ops.append(Operation("rotate", f"Steer_{role[-2:]}", (name,), axis=(0.0, 0.0, 1.0), point=c, angle_rad=s * ang))
    # 4. orient along the tangent (+y) and put the CG ground point at (sR, 0, 0)
    cg_design = (-a, 0.0, 0.0)
    ops.append(Operation("rotate", "Place", everything, axis=(0.0, 0.0, 1.0), point=cg_design, angle_rad=math.pi / 2))
    ops.append(Operation("translate", "Laboratory", everything, vector=(s * R + a, 0.0, 0.0)))
    # 5. yaw by the sideslip about the vertical through the CG (nose out for beta > 0)
    ref = (s * R, 0.0, 0.0)
    cs["CG"] = ref
    if beta != 0.0:
        ops.append(Operation("rotate", "CG", everything, axis=(0.0, 0.0, 1.0), point=ref, angle_rad=-s * beta))
    cs["Laboratory"] = (0.0, 0.0, 0.0)
    mats = {n: np.eye(4) for n in everything}
    for op in ops:
        m = op.matrix()
        for n in op.parts:
            mats[n] = m @ mats[n]
    heading_ang = math.pi / 2 - s * beta
    heading = (math.cos(heading_ang), math.sin(heading_ang), 0.0)
    # wheels: centre, axle (left of the wheel heading), spin for rolling without slip
    bcs: list[WheelBC] = []
    for role in WHEEL_ROLES:
        if role not in by_role:
            continue
        name = by_role[role]
        m = mats[name]
        cd = centre_design(role)
        r_roll = float(cd[2])  # the wheel is not moved vertically by the pose: centre height = rolling radius
        c = m @ np.r_[cd, 1.0]
        if wheels is not None and role in wheels:
            axle = m[:3, :3] @ np.asarray(wheels[role].axis, dtype=float)
            width = wheels[role].width_m
        else:
            h = m[:3, :3] @ np.array([1.0, 0.0, 0.0])
            axle = np.cross([0.0, 0.0, 1.0], h)
            width = wheel_width_m
        axle /= np.linalg.norm(axle)
        contact = c[:3] - np.array([0.0, 0.0, r_roll])
        if straight:
            # the ground (and the air) move against the path, whatever the car's yaw: at rest in the lab
            u_ground = -v * np.array([0.0, 1.0, 0.0])
        else:
            u_ground = -np.cross([0.0, 0.0, om], contact)  # ground at rest in the lab, seen from the rotating frame
        # contact velocity of the spinning wheel: w axle x (-rw z) = -w rw (axle x z); match along the heading
        t = np.cross(axle, [0.0, 0.0, 1.0])
        t /= np.linalg.norm(t)
        w = -float(u_ground @ t) / r_roll
        bcs.append(WheelBC(name, role, _t3(c[:3]), _t3(axle), w, r_roll, width))
    if straight:
        tangent, centre_dir = (0.0, 1.0, 0.0), (-float(twin_direction_sign), 0.0, 0.0)
    else:
        tangent, centre_dir = (0.0, 1.0, 0.0), (-float(s), 0.0, 0.0)
    return Pose(operations=tuple(ops), matrices=mats, wheels=tuple(bcs), reference_point_m=ref, heading=heading,
                path_tangent=tangent, to_centre=centre_dir, omega_z_rad_s=om, coordinate_systems=cs)


def replay(ops: Any, part: str, vertices: NDArray[np.float64]) -> NDArray[np.float64]:
    """Apply the operations that touch *part* one after another to *vertices* (as STAR does)."""
    v = np.asarray(vertices, dtype=float).copy()
    for op in ops:
        if part not in op.parts:
            continue
        if op.kind == "translate":
            v = v + np.asarray(op.vector)
        else:
            m = rotation(op.axis, op.angle_rad, op.point)
            v = v @ m[:3, :3].T + m[:3, 3]
    return v
