"""``csm sweep --at-converged``: move each sweep point to the car's coupled (aero <-> ride) operating point."""

from __future__ import annotations

import dataclasses
import logging
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from vehdyn.constants import GRAVITY_M_S2
from vehdyn.errors import ConfigError, CsmError
from vehdyn.fsutil import csv_text, write_if_changed
from vehdyn.steady import solve_batch

from ..config import CaseConfig
from .points import VARIABLES, case_name, quantize
from .spec import SweepPoint, SweepSpec

log = logging.getLogger(__name__)

CONVERGED_CSV = "converged.csv"  #: --at-converged: each spec point and the coupled pose it was moved to
CONVERGED_COLUMNS = (
    "name", "status", "reason", "from_points", "radius_m", "speed_m_s", "lateral_accel_g", "iterations",
    "ride_height_front_m", "ride_height_rear_m", "roll_deg", "sideslip_deg", "heave_m", "pitch_deg",
    "plain_roll_deg", "plain_sideslip_deg", "extra_roll_deg", "extra_yaw_deg", "cla_m2", "cda_m2", "balance_front",
    "downforce_front_n", "downforce_rear_n", "clamped",
)


def at_converged(spec: SweepSpec) -> tuple[SweepSpec, list[dict[str, Any]]]:
    """The spec moved to where the car actually is: each cornering point at its coupled operating point.

    The base case's vehicle must have ``aero.map`` and the suspension compliance (or the compliance
    alone: constant aero). For every point, :func:`vehdyn.coupled.fixed_point` gives the converged
    ride heights, roll and sideslip; the new point keeps the point's radius and speed, takes the
    converged ride heights (rounded to the 1e-4 mm of the case names) and poses roll and sideslip
    at the coupled values through the case writer's offsets: ``extra_roll = roll_coupled -
    roll_constant-aero + the point's own extra_roll`` (and likewise yaw), because the case writer
    poses the car at the constant-aero solve of :func:`vehdyn.steady.solve_batch` plus the offsets.
    Points that differ only in ride height converge to one pose and become one case. A point the
    coupled solve refuses (outside the map, not converging) is left out with its reason.

    Returns
    -------
    (SweepSpec, rows)
        The new spec (straight references follow as usual: same speed and converged ride heights)
        and the rows of ``converged.csv`` (:data:`CONVERGED_COLUMNS`).
    """
    from vehdyn.coupled import coupling_options, fixed_point, has_coupling, require_compliance, vehicle_aero_model

    if not spec.points:
        return spec, []
    cfg = CaseConfig.from_mapping(spec.point_case(spec.points[0]), spec.base_dir)
    veh = cfg.vehicle
    if not has_coupling(veh):
        raise ConfigError("--at-converged: the base case's vehicle has no aero.map and no suspension compliance "
                          "(vehicle.suspension ride heights and wheel rates); there is no coupled pose to move to")
    comp = require_compliance(veh)
    model = vehicle_aero_model(veh)
    opts = coupling_options(veh)
    new: dict[str, SweepPoint] = {}
    rows: dict[str, dict[str, Any]] = {}
    refused: list[dict[str, Any]] = []
    for p in spec.points:
        if p.straight:
            continue
        v = p.speed_m_s if p.speed_m_s is not None else math.sqrt(float(p.lateral_accel_g or 0.0) * GRAVITY_M_S2
                                                                  * p.radius_m)
        base_row: dict[str, Any] = {"from_points": p.name, "radius_m": p.radius_m, "speed_m_s": v,
                                    "lateral_accel_g": v * v / p.radius_m / GRAVITY_M_S2}
        try:
            pose = fixed_point(veh, model, comp, np.array([v]), np.array([1.0 / p.radius_m]), direction=spec.point_direction(p),
                               load_model=spec.load_model, options=opts)
        except CsmError as exc:
            refused.append({**base_row, "name": "", "status": "refused", "reason": str(exc)})
            continue
        plain = solve_batch(veh, np.array([p.radius_m]), np.array([v]), spec.point_direction(p), spec.load_model)
        roll_c, beta_c = float(pose.roll_rad[0]), float(pose.sideslip_rad[0])
        d_roll = roll_c - float(plain["roll_rad"][0]) + p.extra_roll_rad
        d_yaw = beta_c - float(plain["sideslip_rad"][0]) + p.extra_yaw_rad
        vals: dict[str, float] = {k: float(getattr(p, k)) for k in ("radius_m", "speed_m_s", "lateral_accel_g")
                                  if k in p.given and getattr(p, k) is not None}
        vals["ride_height_front_m"] = quantize("ride_height_front_m", float(pose.ride_height_front_m[0]))
        vals["ride_height_rear_m"] = quantize("ride_height_rear_m", float(pose.ride_height_rear_m[0]))
        vals["extra_yaw_deg"] = quantize("extra_yaw_deg", math.degrees(d_yaw))
        vals["extra_roll_deg"] = quantize("extra_roll_deg", math.degrees(d_roll))
        if p.extra_steer_rad:
            vals["extra_steer_deg"] = quantize("extra_steer_deg", math.degrees(p.extra_steer_rad))
        name = case_name("c", {**vals, "direction": p.direction if "direction" in p.given else None})
        c = pose.coefficients
        if name in rows:
            rows[name]["from_points"] += " " + p.name
            continue
        new[name] = dataclasses.replace(
            p, name=name, ride_height_front_m=vals["ride_height_front_m"], ride_height_rear_m=vals["ride_height_rear_m"],
            extra_yaw_rad=math.radians(vals["extra_yaw_deg"]), extra_roll_rad=math.radians(vals["extra_roll_deg"]),
            given=tuple(k for k in VARIABLES if k in vals) + (("direction",) if "direction" in p.given else ()))
        rows[name] = {**base_row, "name": name, "status": "converged", "reason": "", "iterations": int(pose.iterations[0]),
                      "ride_height_front_m": float(pose.ride_height_front_m[0]),
                      "ride_height_rear_m": float(pose.ride_height_rear_m[0]),
                      "roll_deg": math.degrees(roll_c), "sideslip_deg": math.degrees(beta_c),
                      "heave_m": float(pose.heave_m[0]), "pitch_deg": math.degrees(float(pose.pitch_rad[0])),
                      "plain_roll_deg": math.degrees(float(plain["roll_rad"][0])),
                      "plain_sideslip_deg": math.degrees(float(plain["sideslip_rad"][0])),
                      "extra_roll_deg": vals["extra_roll_deg"], "extra_yaw_deg": vals["extra_yaw_deg"],
                      "cla_m2": float(np.ravel(c["cla_m2"])[0]), "cda_m2": float(np.ravel(c["cda_m2"])[0]),
                      "balance_front": float(np.ravel(c["balance_front"])[0]),
                      "downforce_front_n": float(np.ravel(pose.loads.downforce_front_n)[0]),
                      "downforce_rear_n": float(np.ravel(pose.loads.downforce_rear_n)[0]),
                      "clamped": " ".join(pose.clamped)}
    for r in refused:
        log.warning("--at-converged: point %s left out: %s", r["from_points"], r["reason"])
    if not new:
        raise ConfigError("--at-converged: no point has a coupled operating point (reasons: "
                          + "; ".join(f"{r['from_points']}: {r['reason']}" for r in refused) + ")")
    varied = tuple(k for k in (*VARIABLES, "direction") if any(k in q.given for q in new.values()))
    out_spec = dataclasses.replace(spec, points=tuple(new.values()), varied=varied)
    return out_spec, list(rows.values()) + refused


def write_converged_csv(out_dir: str | Path, rows: Sequence[Mapping[str, Any]]) -> Path:
    """Write ``converged.csv`` (:data:`CONVERGED_COLUMNS`) into the sweep folder."""
    from .build import claim_sweep_dir

    claim_sweep_dir(Path(out_dir).resolve())  # refuses a folder csm did not make, before writing into it
    p = Path(out_dir) / CONVERGED_CSV
    write_if_changed(p, csv_text(rows, CONVERGED_COLUMNS))
    return p

