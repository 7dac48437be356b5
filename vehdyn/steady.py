"""Steady-state cornering: the CSM paper's 2-DoF bicycle model, with a four-wheel load option.

Sign convention of the results ("turn sense"): steer, sideslip, roll, slip angles and lateral
forces are positive in the sense of the turn, so a left and a right turn at the same radius and
speed give the same numbers: steer into the turn; sideslip beta > 0 when the CG velocity points
inward of the heading (nose out, the low-speed case); roll > 0 leaning out of the turn; slip angle
> 0 when it makes force toward the turn centre. Positions are in the laboratory frame: origin at
the turn centre, z up; the CG at (+R, 0, 0) heading +y for a left turn and at (-R, 0, 0) heading +y
for a right turn (the mirror image x -> -x). The tyre model itself works in ISO-W; the one
conversion is in :func:`_axle_slip`.

Equations (Gillespie, Fundamentals of Vehicle Dynamics, ch. 6; CSM paper):
    a_y = V²/R, Ω = V/R
    Fy_f = m a_y CG_x,  Fy_r = m a_y (1 - CG_x)                 (yaw and lateral equilibrium)
    δ = L/R + α_F - α_R,   β = c/R - α_R,  c = L·CG_x,  φ = roll_sensitivity · a_y[G]
    δ_in/out = δ_mid ± (p/100)(δ_iA - δ_oA)/2 + (α_F - α_R),  δ_iA,oA = atan(L/(R ∓ t_f/2))
Wheel velocities are rigid-body, v = Ω × r (not the paper's printed sqrt(a_c g r) formula, which
holds only at r = R; see docs/vehdyn.md).
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .chassis import vehicle_lltd_front
from .config import as_float
from .constants import GRAVITY_M_S2
from .errors import ConfigError, ConvergenceError
from .tyre import MFCurve
from .vehicle import Vehicle

log = logging.getLogger(__name__)
FloatArray = NDArray[np.float64]
Direction = Literal["left", "right"]
LoadModel = Literal["bicycle", "four_wheel"]
WHEELS = ("FL", "FR", "RL", "RR")


def direction_sign(direction: str) -> int:
    if direction == "left":
        return 1
    if direction == "right":
        return -1
    raise ConfigError(f"operating_point.direction = {direction!r}: must be left or right")


# ----------------------------------------------------------------------------------------------
# loads and axle slip (vectorised)
# ----------------------------------------------------------------------------------------------

@dataclass(frozen=True, slots=True, kw_only=True)
class AeroLoads:
    """Aerodynamic loads on the car at its pose (arrays broadcast with the operating points).

    Parameters
    ----------
    downforce_front_n, downforce_rear_n : array_like
        Downforce on the front and rear axle [N] (positive down).
    side_force_n : array_like
        Side force toward the turn centre [N] (turn sense).
    yaw_moment_nm : array_like
        Yaw moment about the vertical through the CG [N·m] (turn sense: > 0 yaws into the turn).
    """

    downforce_front_n: Any
    downforce_rear_n: Any
    side_force_n: Any = 0.0
    yaw_moment_nm: Any = 0.0


def wheel_loads(veh: Vehicle, speed_m_s: ArrayLike, lateral_accel_m_s2: ArrayLike,
                load_model: LoadModel = "bicycle",
                aero_loads: AeroLoads | None = None) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Vertical loads [N] (front inner, front outer, rear inner, rear outer).

    Static weight split by CG_x plus downforce split by the aero balance; in ``four_wheel`` mode
    the lateral load transfer m a_y h is shared by the roll-stiffness distribution χ_f
    (:func:`vehdyn.chassis.vehicle_lltd_front`: ``roll_stiffness_front_fraction``, or the front/rear
    roll stiffnesses with the chassis torsional stiffness from ``vehicle.suspension``):
    ΔFz_f = m a_y h χ_f / t_f, ΔFz_r = m a_y h (1-χ_f) / t_r (roll-centre geometry neglected).
    With *aero_loads* (the coupled solve, :mod:`vehdyn.coupled`) the axle downforces are those
    instead of the constant CLA and balance.
    """
    v = np.asarray(speed_m_s, dtype=float)
    ay = np.asarray(lateral_accel_m_s2, dtype=float)
    df = veh.aero.downforce_n(v)
    if aero_loads is not None:
        if veh.total_vertical_load_n is not None:
            raise ConfigError(f"vehicle {veh.name}: total_vertical_load_n fixes weight + downforce; it cannot be used "
                              "with pose-dependent aero loads (remove it)")
        front = veh.weight_n * veh.front_weight_fraction + np.asarray(aero_loads.downforce_front_n, dtype=float) + 0.0 * v
        rear = veh.weight_n * (1.0 - veh.front_weight_fraction) + np.asarray(aero_loads.downforce_rear_n, dtype=float) \
            + 0.0 * v
    elif veh.total_vertical_load_n is not None:
        total = np.full_like(v, veh.total_vertical_load_n)
        front = total * veh.front_weight_fraction
        rear = total - front
    else:
        front = veh.weight_n * veh.front_weight_fraction + df * veh.aero.balance_front
        rear = veh.weight_n * (1.0 - veh.front_weight_fraction) + df * (1.0 - veh.aero.balance_front)
    if load_model == "bicycle":
        dz_f = np.zeros_like(ay)
        dz_r = np.zeros_like(ay)
    elif load_model == "four_wheel":
        m_ay_h = veh.mass_kg * np.abs(ay) * veh.cg_height_m
        chi_f = vehicle_lltd_front(veh)  # roll-stiffness split, with chassis compliance when given
        dz_f = m_ay_h * chi_f / veh.track_front_m
        dz_r = m_ay_h * (1.0 - chi_f) / veh.track_rear_m
    else:
        raise ConfigError(f"operating_point.load_model = {load_model!r}: must be bicycle or four_wheel")
    # an inner wheel cannot pull the road: beyond lift-off it carries 0 and the outer the whole axle
    dz_f = np.minimum(dz_f, 0.5 * front)
    dz_r = np.minimum(dz_r, 0.5 * rear)
    return 0.5 * front - dz_f, 0.5 * front + dz_f, 0.5 * rear - dz_r, 0.5 * rear + dz_r


def golden_max(f: Any, lo: FloatArray, hi: FloatArray, iters: int = 40) -> FloatArray:
    """Vectorised golden-section search for the maximiser of unimodal f on [lo, hi].

    One evaluation of f per iteration; 40 iterations shrink the bracket by 0.618^40 = 4e-9.
    """
    invphi = (math.sqrt(5.0) - 1.0) / 2.0
    a, b = lo.copy(), hi.copy()
    c = b - invphi * (b - a)
    d = a + invphi * (b - a)
    fc, fd = f(c), f(d)
    for _ in range(iters):
        left = fc > fd  # maximum in [a, d]
        a = np.where(left, a, c)
        b = np.where(left, d, b)
        new = np.where(left, b - invphi * (b - a), a + invphi * (b - a))
        fn = f(new)
        c, d, fc, fd = (np.where(left, new, d), np.where(left, c, new),
                        np.where(left, fn, fd), np.where(left, fc, fn))
    return 0.5 * (a + b)


def _axle_slip(veh: Vehicle, fy_axle_n: FloatArray, fz_in: FloatArray, fz_out: FloatArray,
               sign: int, load_model: LoadModel) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, Any]:
    """Common axle slip angle (turn sense) for a demanded axle force (turn sense, >= 0).

    Returns (slip_rad, fy_in_n, fy_out_n, capacity_n, saturated). Saturated axles are truncated at
    their peak. This is the one place where turn sense meets ISO-W.

    The tyre's parameter set describes one side of the car (TYRESIDE, default left); the wheels of
    the other side run the mirrored tyre, F_m(alpha) = -F(-alpha). The solve is done in the frame of
    a left turn (inner wheels on the left, force toward the centre = ISO-W +Fy): a right turn is
    the mirror image of a left turn, so it gives the same turn-sense results exactly, offsets
    (SHy, SVy, asymmetric Ey) included. *sign* is kept for the caller's wheel bookkeeping.
    """
    del sign  # left-turn frame for both directions (see above)
    tyre = veh.tyre
    p = veh.tyre_pressure_pa
    parameter_side_is_left = getattr(tyre, "side", "left") == "left"

    def curves(fz_i: FloatArray, fz_o: FloatArray) -> tuple[MFCurve, MFCurve]:
        ci = tyre.lateral_curve(fz_i, 0.0, p)
        co = tyre.lateral_curve(fz_o, 0.0, p)
        return (ci, co.mirrored()) if parameter_side_is_left else (ci.mirrored(), co)

    if load_model == "bicycle":
        fz = np.maximum(0.5 * (fz_in + fz_out), 1e-9)
        curve = tyre.lateral_curve(fz, 0.0, p)  # one curve, one peak: fast single solves
        if curve.is_odd():  # a symmetric tyre: the mirrored wheel is the same curve
            peak = curve.peak(+1)
            a_iso, sat_b = curve.inverse(0.5 * fy_axle_n, side=+1, peak=peak)
            cap = 2.0 * np.abs(peak[0])
            fy_w = curve.force(a_iso)
            return -a_iso, fy_w, fy_w, cap, sat_b
        fz_in = fz_out = fz  # asymmetric tyre: both wheels at the mean load, solved together below
    # two wheels on one axle share the slip angle: solve Fy_in(a) + Fy_out(a) = demand.
    # Each tyre's Magic Formula curve is built once (the factors cost far more than an evaluation);
    # a lifted wheel (Fz = 0) contributes nothing.
    up_in = fz_in > 0.0
    up_out = fz_out > 0.0
    w_in = up_in.astype(float)
    w_out = up_out.astype(float)
    c_in, c_out = curves(np.where(up_in, fz_in, 1.0), np.where(up_out, fz_out, 1.0))
    sign = 1
    _, a_in = c_in.peak(sign)
    _, a_out = c_out.peak(sign)
    a_in = np.where(up_in, a_in, a_out)

    def total(a: FloatArray) -> FloatArray:
        return sign * (w_in * c_in.force(a) + w_out * c_out.force(a))

    lo_pk = np.minimum(a_in, a_out)
    hi_pk = np.maximum(a_in, a_out)
    a_pk = np.where(hi_pk - lo_pk > 1e-12, golden_max(total, lo_pk, hi_pk), a_in)
    cap = total(a_pk)
    sat = fy_axle_n > cap
    target = np.minimum(fy_axle_n, cap)
    # bracket: zero-force slip (from the outer tyre's curve) to the axle peak; total() is monotone there
    a0, _ = c_out.inverse(np.zeros_like(fz_out))
    lo, hi = a0.copy(), a_pk.copy()
    flo = total(lo) - target
    fhi = total(hi) - target
    a = hi.copy()
    # Illinois regula falsi, vectorised
    side = np.zeros_like(lo)
    for _ in range(80):
        denom = fhi - flo
        a = np.where(np.abs(denom) > 0, hi - fhi * (hi - lo) / np.where(denom != 0, denom, 1.0), 0.5 * (lo + hi))
        fa = total(a) - target
        same = np.sign(fa) == np.sign(fhi)
        lo = np.where(same, lo, hi)
        flo = np.where(same, np.where(side == 1, 0.5 * flo, flo), fhi)
        hi, fhi = a, fa
        side = np.where(same, 1, -1)
        if np.all(np.abs(fa) <= 1e-9 * np.maximum(1.0, target)):
            break
    else:
        if not np.all(np.abs(fa) <= 1e-6 * np.maximum(1.0, target)):
            raise ConvergenceError("four-wheel axle slip angle: regula falsi did not converge in 80 iterations")
    fy_in = sign * w_in * c_in.force(a)
    fy_out = sign * w_out * c_out.force(a)
    return -sign * a, fy_in, fy_out, cap, sat


# ----------------------------------------------------------------------------------------------
# batch solver
# ----------------------------------------------------------------------------------------------

def solve_batch(veh: Vehicle, radius_m: ArrayLike, speed_m_s: ArrayLike, direction: Direction = "left",
                load_model: LoadModel = "bicycle", aero_loads: AeroLoads | None = None) -> dict[str, Any]:
    """Solve many operating points at once (arrays broadcast). No checks, no warnings: flags only.

    Returns arrays keyed like :meth:`SteadyState.to_dict` (SI, radians) plus ``saturated_front``
    and ``saturated_rear`` flags and per-wheel arrays of shape (4, n) in the order FL, FR, RL, RR.

    *aero_loads* (pose-dependent aero of the coupled solve): axle downforces replace the constant
    CLA split, and the side force S (toward the centre) and yaw moment N (turn sense) enter the
    lateral and yaw equilibrium, Fy_f + Fy_r = m a_y - S, Fy_f a - Fy_r b + N = 0, so
    Fy_f = ((m a_y - S) b - N) / L. Without it the results are those of the constant-aero model.
    """
    s = direction_sign(direction)
    r, v = np.broadcast_arrays(np.asarray(radius_m, dtype=float), np.asarray(speed_m_s, dtype=float))
    r = r.astype(float).ravel()
    v = v.astype(float).ravel()
    ay = v * v / r
    omega = v / r
    fzfi, fzfo, fzri, fzro = wheel_loads(veh, v, ay, load_model, aero_loads)
    m_ay = veh.mass_kg * ay
    if aero_loads is None:
        fyf = m_ay * veh.front_weight_fraction
        fyr = m_ay * (1.0 - veh.front_weight_fraction)
    else:
        demand = m_ay - np.asarray(aero_loads.side_force_n, dtype=float)
        fyf = np.asarray((demand * veh.cg_to_rear_m - np.asarray(aero_loads.yaw_moment_nm, dtype=float))
                         / veh.wheelbase_m + 0.0 * v, dtype=float)
        fyr = np.asarray(demand - fyf + 0.0 * v, dtype=float)
    if load_model == "bicycle":
        # one vectorised tyre call for both axles
        a2, fi2, fo2, cap2, sat2 = _axle_slip(veh, np.concatenate([fyf, fyr]), np.concatenate([fzfi, fzri]),
                                              np.concatenate([fzfo, fzro]), s, load_model)
        n = r.size
        af, ar = a2[:n], a2[n:]
        fyfi, fyri = fi2[:n], fi2[n:]
        fyfo, fyro = fo2[:n], fo2[n:]
        capf, capr = cap2[:n], cap2[n:]
        satf, satr = sat2[:n], sat2[n:]
    else:
        af, fyfi, fyfo, capf, satf = _axle_slip(veh, fyf, fzfi, fzfo, s, load_model)
        ar, fyri, fyro, capr, satr = _axle_slip(veh, fyr, fzri, fzro, s, load_model)
    L = veh.wheelbase_m
    tf = veh.track_front_m
    steer_c = L / r + af - ar
    d_ia = np.arctan(L / (r - 0.5 * tf))
    d_oa = np.arctan(L / (r + 0.5 * tf))
    mid = 0.5 * (d_ia + d_oa)
    half = 0.5 * (d_ia - d_oa) * veh.ackermann_pct / 100.0
    steer_in = mid + half + (af - ar)
    steer_out = mid - half + (af - ar)
    beta = veh.cg_to_rear_m / r - ar
    ay_g = ay / GRAVITY_M_S2
    roll = np.radians(veh.roll_sensitivity_deg_per_g * ay_g)
    out: dict[str, Any] = {
        "speed_m_s": v, "radius_m": r, "lateral_accel_m_s2": ay, "lateral_accel_g": ay_g, "yaw_rate_rad_s": omega,
        "steer_center_rad": steer_c, "steer_inner_rad": steer_in, "steer_outer_rad": steer_out,
        "sideslip_rad": beta, "roll_rad": roll, "slip_front_rad": af, "slip_rear_rad": ar,
        "axle_force_front_n": fyf, "axle_force_rear_n": fyr, "capacity_front_n": capf, "capacity_rear_n": capr,
        "saturated_front": satf, "saturated_rear": satr,
    }
    out.update(_wheel_kinematics(veh, r, v, s, beta, steer_in, steer_out))
    # loads and forces per wheel, FL FR RL RR (inner is left for a left turn)
    if s > 0:
        out["load_n"] = np.stack([fzfi, fzfo, fzri, fzro])
        out["lateral_force_n"] = np.stack([fyfi, fyfo, fyri, fyro])
    else:
        out["load_n"] = np.stack([fzfo, fzfi, fzro, fzri])
        out["lateral_force_n"] = np.stack([fyfo, fyfi, fyro, fyri])
    out["slip_rad"] = np.stack([af, af, ar, ar])
    return out


def _wheel_kinematics(veh: Vehicle, r: FloatArray, v: FloatArray, s: int, beta: FloatArray,
                      steer_in: FloatArray, steer_out: FloatArray) -> dict[str, FloatArray]:
    """Rigid-body wheel kinematics in the lab frame (turn centre at the origin, z up)."""
    omega_z = s * v / r  # yaw rate about +z
    heading = 0.5 * math.pi - s * beta  # car x-axis angle in the lab (nose out by beta)
    ex = np.stack([np.cos(heading), np.sin(heading)])
    ey = np.stack([-np.sin(heading), np.cos(heading)])
    cg = np.stack([s * r, np.zeros_like(r)])
    a, b = veh.cg_to_front_m, veh.cg_to_rear_m
    tf, tr = veh.track_front_m, veh.track_rear_m
    # (longitudinal offset, lateral offset (left +), steer about z in ISO sense)
    st_left = np.where(s > 0, steer_in, steer_out) * s
    st_right = np.where(s > 0, steer_out, steer_in) * s
    geo = [(a, 0.5 * tf, st_left), (a, -0.5 * tf, st_right), (-b, 0.5 * tr, 0.0 * r), (-b, -0.5 * tr, 0.0 * r)]
    pos, vel, hdg, axle, omega_w, kin_slip = [], [], [], [], [], []
    for dx, dy, st in geo:
        p = cg + dx * ex + dy * ey
        u = np.stack([-omega_z * p[1], omega_z * p[0]])  # Ω × r
        h_ang = heading + st
        h = np.stack([np.cos(h_ang), np.sin(h_ang)])
        along = u[0] * h[0] + u[1] * h[1]
        cross = h[0] * u[1] - h[1] * u[0]
        pos.append(np.stack([p[0], p[1], np.full_like(r, veh.loaded_radius_m)]))
        vel.append(np.stack([u[0], u[1], np.zeros_like(r)]))
        hdg.append(np.stack([h[0], h[1], np.zeros_like(r)]))
        axle.append(np.stack([-h[1], h[0], np.zeros_like(r)]))  # spin axis, to the wheel's left
        omega_w.append(along / veh.loaded_radius_m)
        kin_slip.append(-s * np.arctan2(cross, along))
    return {
        "position_m": np.stack(pos), "velocity_m_s": np.stack(vel), "heading": np.stack(hdg),
        "axle_direction": np.stack(axle), "omega_rad_s": np.stack(omega_w),
        "wheel_speed_m_s": np.linalg.norm(np.stack(vel), axis=1), "kinematic_slip_rad": np.stack(kin_slip),
    }


# ----------------------------------------------------------------------------------------------
# single operating point with checks, warnings and the feasible limit
# ----------------------------------------------------------------------------------------------

@dataclass(frozen=True, slots=True, kw_only=True)
class SteadyState:
    """One solved steady turn (SI inside; :meth:`to_dict` converts angles to degrees at the edge)."""

    direction: Direction
    load_model: LoadModel
    data: dict[str, Any]
    warnings: tuple[str, ...] = ()
    max_lateral_accel_g: float | None = None
    max_speed_m_s: float | None = None
    limiting_axle: str | None = None
    extra: dict[str, Any] = field(default_factory=dict)

    def __getitem__(self, key: str) -> Any:
        v = self.data[key]
        return v.item() if isinstance(v, np.ndarray) and v.size == 1 else v

    @property
    def inner_wheels(self) -> tuple[str, str]:
        return ("FL", "RL") if self.direction == "left" else ("FR", "RR")

    def wheel(self, name: str) -> dict[str, Any]:
        i = WHEELS.index(name)
        d = self.data
        return {
            "load_n": float(d["load_n"][i, 0]),
            "lateral_force_n": float(d["lateral_force_n"][i, 0]),
            "slip_deg": math.degrees(float(d["slip_rad"][i, 0])),
            "kinematic_slip_deg": math.degrees(float(d["kinematic_slip_rad"][i, 0])),
            "speed_m_s": float(d["wheel_speed_m_s"][i, 0]),
            "omega_rad_s": float(d["omega_rad_s"][i, 0]),
            "position_m": [float(x) for x in d["position_m"][i, :, 0]],
            "velocity_m_s": [float(x) for x in d["velocity_m_s"][i, :, 0]],
            "heading": [float(x) for x in d["heading"][i, :, 0]],
            "axle_direction": [float(x) for x in d["axle_direction"][i, :, 0]],
            "inner": name in self.inner_wheels,
        }

    def to_dict(self) -> dict[str, Any]:
        """The JSON object of ``csm solve --json`` (degrees at this edge only)."""
        g = self.__getitem__
        out: dict[str, Any] = {
            "direction": self.direction,
            "load_model": self.load_model,
            "speed_m_s": g("speed_m_s"),
            "radius_m": g("radius_m"),
            "lateral_accel_g": g("lateral_accel_g"),
            "lateral_accel_m_s2": g("lateral_accel_m_s2"),
            "yaw_rate_rad_s": g("yaw_rate_rad_s"),
        }
        for k in ("steer_center", "steer_inner", "steer_outer", "sideslip", "roll", "slip_front", "slip_rear"):
            out[f"{k}_deg"] = math.degrees(g(f"{k}_rad"))
        out.update({
            "axle_force_front_n": g("axle_force_front_n"), "axle_force_rear_n": g("axle_force_rear_n"),
            "capacity_front_n": g("capacity_front_n"), "capacity_rear_n": g("capacity_rear_n"),
            "saturated_front": bool(g("saturated_front")), "saturated_rear": bool(g("saturated_rear")),
            "max_lateral_accel_g": self.max_lateral_accel_g, "max_speed_m_s": self.max_speed_m_s,
            "limiting_axle": self.limiting_axle,
            "warnings": list(self.warnings),
            "sign_convention": "angles and lateral forces positive in the sense of the turn; positions in the lab "
                               "frame, turn centre at the origin, z up, car heading +y",
            "wheels": {w: self.wheel(w) for w in WHEELS},
        })
        out.update(self.extra)
        return out


#: mechanical (caster) trail used when the vehicle YAML gives none [m]: about 4.5 deg caster with no
#: spindle offset on a 0.2 m loaded radius, typical of FSAE cars (R tan(caster) = 0.016 m)
DEFAULT_MECHANICAL_TRAIL_M: float = 0.015


def aligning_report(veh: Vehicle, st: SteadyState) -> dict[str, Any]:
    """Aligning moment Mz per wheel and the steering-axis moment of the front axle, in turn sense.

    Mz is evaluated by the tyre model (MF 5.2/6.1/6.2 with aligning coefficients) at each wheel's load
    and slip angle, kappa = 0, gamma = 0; the wheels of the side the .tir does not describe use the
    mirrored tyre, Mz_m(alpha) = -Mz(-alpha). Sign: positive in the sense of the turn (about z up
    for a left turn); an aligning (self-centring) moment is negative.

    Steering-axis moment (front axle, both wheels): ``M = sum(Mz - t_m Fy)``, the tyre's aligning
    moment plus the lateral force acting at the mechanical (caster) trail ``t_m`` behind the
    kingpin axis' ground point. Assumed geometry: the kingpin axis meets the ground ``t_m`` ahead of
    the contact centre (``vehicle.steering.mechanical_trail_m``, default
    :data:`DEFAULT_MECHANICAL_TRAIL_M`); free rolling (Fx = 0, so the scrub radius drops out); the
    kingpin-inclination and caster components of the vertical load (jacking) are not modelled.
    """
    tyre = veh.tyre
    steering = dict(veh.steering or {})
    unknown = set(steering) - {"mechanical_trail_m"}
    if unknown:
        raise ConfigError(f"vehicle.steering: unknown key(s) {sorted(unknown)}; allowed: mechanical_trail_m")
    given = "mechanical_trail_m" in steering
    trail_m = as_float(steering.get("mechanical_trail_m", DEFAULT_MECHANICAL_TRAIL_M), "vehicle.steering.mechanical_trail_m",
                       lo=-0.1, hi=0.1, unit="m")
    geometry = (f"mechanical trail {trail_m * 1000:.1f} mm " + ("(vehicle.steering.mechanical_trail_m)" if given else
                "(default: the vehicle YAML gives no steering geometry; set vehicle.steering.mechanical_trail_m)")
                + "; Fx = 0; kingpin inclination and caster jacking not modelled")
    has_mz = bool(getattr(tyre, "has_aligning", lambda: False)())
    out: dict[str, Any] = {"steering_geometry": geometry}
    d = st.data
    fz = np.asarray(d["load_n"][:, 0], dtype=float)
    fy_turn = np.asarray(d["lateral_force_n"][:, 0], dtype=float)
    slip_turn = np.asarray(d["slip_rad"][:, 0], dtype=float)
    if not has_mz:
        out["aligning_moment"] = f"not evaluated: tyre {tyre.name} has no aligning-moment coefficients (QDZ1, QCZ1)"
        mz = np.zeros(4)
    else:
        # left-turn frame (as the solve): inner wheels on the left, ISO-W slip = -turn-sense slip
        inner = np.array([w in st.inner_wheels for w in WHEELS])
        a_iso = -slip_turn
        direct = inner == (getattr(tyre, "side", "left") == "left")
        mz_direct = tyre.mz(a_iso, fz, 0.0, veh.tyre_pressure_pa)  # type: ignore[attr-defined]
        mz_mirror = -tyre.mz(-a_iso, fz, 0.0, veh.tyre_pressure_pa)  # type: ignore[attr-defined]
        mz = np.where(fz > 0.0, np.where(direct, mz_direct, mz_mirror), 0.0)
        out["aligning_moment_nm"] = {w: float(mz[i]) for i, w in enumerate(WHEELS)}
    m_axis = mz[:2] - trail_m * fy_turn[:2]
    out["steering_axis_moment_nm"] = {"FL": float(m_axis[0]), "FR": float(m_axis[1]), "front_total": float(m_axis.sum())}
    return out


def max_speed(veh: Vehicle, radius_m: float, load_model: LoadModel = "bicycle",
              v_hi_m_s: float = 150.0) -> tuple[float, str]:
    """Largest steady speed [m/s] at *radius_m* the tyres can hold (both axles unsaturated).

    Returns (speed, limiting axle 'front'|'rear'|'none'). 'none' with speed = inf: the car is not
    grip-limited up to *v_hi_m_s* (downforce grip grows faster than the centripetal demand).
    """
    r = float(radius_m)

    def feasible(v: FloatArray) -> tuple[Any, Any, Any]:
        d = solve_batch(veh, np.full_like(v, r), v, "left", load_model)
        return ~(d["saturated_front"] | d["saturated_rear"]), d["saturated_front"], d["saturated_rear"]

    # coarse scan, then a vectorised bracketing search: each round evaluates 16 speeds in the
    # bracket at once and keeps the cell holding the first infeasible one (17x shrink per round)
    grid = np.linspace(0.5, v_hi_m_s, 128)
    ok, sf, sr = feasible(grid)
    if ok.all():
        return math.inf, "none"
    if not ok[0]:
        raise ConvergenceError(f"no steady speed is feasible at radius {r} m, even 0.5 m/s")
    i = int(np.argmin(ok))
    lo, hi = float(grid[i - 1]), float(grid[i])
    while hi - lo > 1e-10 * hi:
        pts = np.linspace(lo, hi, 18)[1:-1]
        okp = feasible(pts)[0]
        if okp.all():
            lo = float(pts[-1])
        elif not okp[0]:
            hi = float(pts[0])
        else:
            j = int(np.argmin(okp))
            lo, hi = float(pts[j - 1]), float(pts[j])
    _, sf1, sr1 = feasible(np.array([hi]))
    axle = "front" if sf1[0] and not sr1[0] else "rear" if sr1[0] and not sf1[0] else "both"
    return lo, axle


def check_operating_point(veh: Vehicle, radius_m: float, speed_m_s: float | None, lateral_accel_g: float | None,
                          direction: str) -> tuple[float, float, float]:
    """Validate a steady turn; returns (radius_m, speed_m_s, lateral_accel_g).

    Exactly one of speed or lateral acceleration; a lateral acceleration above the car's cap is
    refused with the allowed range (ConfigError naming the key).
    """
    r = as_float(radius_m, "operating_point.radius_m", lo=0.0, lo_open=True, hi=1e6, unit="m")
    direction_sign(direction)
    if (speed_m_s is None) == (lateral_accel_g is None):
        raise ConfigError("operating_point: give exactly one of speed_m_s or lateral_accel_g")
    cap = veh.lateral_accel_cap_g
    if speed_m_s is not None:
        v = as_float(speed_m_s, "operating_point.speed_m_s", lo=0.0, lo_open=True, hi=150.0, unit="m/s")
        ay_g = v * v / r / GRAVITY_M_S2
        if ay_g > cap:
            raise ConfigError(
                f"operating_point.speed_m_s = {v:g} m/s at radius {r:g} m gives {ay_g:.3f} G: exceeds the "
                f"lateral-acceleration cap {cap:g} G (vehicle.lateral_accel_cap_g); allowed speed <= "
                f"{math.sqrt(cap * GRAVITY_M_S2 * r):.3f} m/s")
    else:
        ay_g = as_float(lateral_accel_g, "operating_point.lateral_accel_g", lo=0.0, lo_open=True, hi=cap,
                        unit="G (vehicle.lateral_accel_cap_g)")
        v = math.sqrt(ay_g * GRAVITY_M_S2 * r)
    return r, v, ay_g


def solve(veh: Vehicle, radius_m: float, *, speed_m_s: float | None = None, lateral_accel_g: float | None = None,
          direction: Direction = "left", load_model: LoadModel = "bicycle", log_warnings: bool = True) -> SteadyState:
    """Solve one steady turn, checked and with the paper's stability warning.

    Give exactly one of *speed_m_s* or *lateral_accel_g*. A lateral acceleration above the car's
    cap raises ConfigError; a demand above the tyres' capacity (under the cap) is solved truncated
    at the peak, with a warning naming the saturated axle and the largest feasible lateral
    acceleration at that radius. The warnings are logged (``log_warnings=False``: only returned, in
    ``SteadyState.warnings``, e.g. for a turn solved on behalf of its straight twin).
    """
    r, v, ay_g = check_operating_point(veh, radius_m, speed_m_s, lateral_accel_g, direction)
    d = solve_batch(veh, np.array([r]), np.array([v]), direction, load_model)
    warnings: list[str] = []
    vmax: float | None = None
    aymax: float | None = None
    axle: str | None = None
    if bool(d["saturated_front"][0]) or bool(d["saturated_rear"][0]):
        vmax, axle = max_speed(veh, r, load_model)
        aymax = vmax * vmax / r / GRAVITY_M_S2
        which = [n for n, k in (("front", "saturated_front"), ("rear", "saturated_rear")) if bool(d[k][0])]
        for n in which:
            demand = float(d[f"axle_force_{n}_n"][0])
            capn = float(d[f"capacity_{n}_n"][0])
            warnings.append(
                f"stability warning: {n} axle saturates at {ay_g:.3f} G and {v:.2f} m/s (demand {demand:.0f} N > "
                f"capacity {capn:.0f} N); its force is truncated at the peak. Largest feasible lateral "
                f"acceleration at R = {r:g} m: {aymax:.3f} G ({vmax:.2f} m/s, {axle} axle limits)")
        if len(which) == 2:
            warnings.append(f"both axles saturate at {ay_g:.3f} G: no steady turn exists at {v:.2f} m/s, R = {r:g} m; "
                            "the pose (and a CFD case of it) is not a state the car can hold")
        if log_warnings:
            for w in warnings:
                log.warning(w)
    # implausible but valid (issue 16): inner wheels off the ground, e.g. from cg_height_m: 2
    lifted = [w for w, fz in zip(WHEELS, np.ravel(d["load_n"][:, 0]), strict=True) if fz <= 1e-9 * veh.weight_n]
    if lifted:
        w = (f"{' and '.join(lifted)} carry no load at {ay_g:.3f} G: "
             + ("a two-wheel pose (the car would roll over; is vehicle.cg_height_m = "
                f"{veh.cg_height_m:g} m right?)" if len(lifted) >= 2 else "an inner wheel lifts off"))
        if log_warnings:
            log.warning(w)
        warnings.append(w)
    return SteadyState(direction=direction, load_model=load_model, data=d, warnings=tuple(warnings),
                       max_lateral_accel_g=aymax, max_speed_m_s=vmax, limiting_axle=axle)
