"""Sweep specs: validated points from a grid, a CSV table or a Latin hypercube; deterministic case names.

See :mod:`cfdsetup.sweep` for the sweep folder layout. A point's case name is its values (rounded
to 4 decimals in the name's unit, :func:`quantize`), and :meth:`SweepSpec.point_hash` fingerprints
everything that decides its case files (the point's case mapping, the referenced files, the case
writer's source and the csm version), so a rebuild touches only points whose inputs changed.
"""

from __future__ import annotations

import copy
import hashlib
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from vehdyn import __version__ as csm_version
from vehdyn.config import as_float, check_keys, get_bool, load_yaml, resolve_path
from vehdyn.constants import GRAVITY_M_S2
from vehdyn.errors import ConfigError, CsmError
from vehdyn.fsutil import sha256_file
from vehdyn.steady import Direction, LoadModel

from ..config import CaseConfig, check_name
from ..slurm import SlurmSpec
from .fingerprint import writer_fingerprint
from .points import VARIABLES, case_name, grid_rows, lhs_rows, quantize, table_rows

SWEEP_KEYS = ("name", "description", "base", "overrides", "points", "straight_reference", "previews", "slurm")


@dataclass(frozen=True, slots=True, kw_only=True)
class SweepPoint:
    """One point: the operating point, ride heights and pose offsets it gives the base case (SI).

    Exactly one of ``speed_m_s`` or ``lateral_accel_g`` is set (as for a case's operating point).
    ``given`` lists the sweep variables that define the point (the rest comes from the base case).
    """

    name: str
    straight: bool = False
    #: a straight reference posed as its turn (straight_reference: turn): radius, direction and offsets are the turn's
    posed: bool = False
    radius_m: float
    speed_m_s: float | None = None
    lateral_accel_g: float | None = None
    ride_height_front_m: float
    ride_height_rear_m: float
    extra_yaw_rad: float = 0.0
    extra_roll_rad: float = 0.0
    extra_steer_rad: float = 0.0
    direction: Direction | None = None  #: turn direction of this point (None: the base case's)
    fan_speed_fraction: float | None = None  #: every fan's speed fraction (None: the base case's)
    given: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        check_name(self.name, "sweep point name")
        if (self.speed_m_s is None) == (self.lateral_accel_g is None):
            raise ConfigError(f"sweep point {self.name}: exactly one of speed_m_s or lateral_accel_g is required")
        for k in ("radius_m", "ride_height_front_m", "ride_height_rear_m"):
            v = VARIABLES[k]
            as_float(getattr(self, k), f"sweep point {self.name}: {k}", lo=v.lo, hi=v.hi, unit=v.unit)

    def case_mapping(self, base_raw: Mapping[str, Any], direction: str, load_model: str) -> dict[str, Any]:
        """The case YAML mapping of this point (a deep copy of the base with this point's values)."""
        raw = copy.deepcopy(dict(base_raw))
        raw["name"] = self.name
        op: dict[str, Any] = {"radius_m": self.radius_m, "direction": self.direction or direction,
                              "load_model": load_model}
        if self.speed_m_s is not None:
            op["speed_m_s"] = self.speed_m_s
        else:
            op["lateral_accel_g"] = self.lateral_accel_g
        raw["operating_point"] = op
        geo = dict(raw.get("geometry") or {})
        geo["ride_height_front_m"] = self.ride_height_front_m
        geo["ride_height_rear_m"] = self.ride_height_rear_m
        if self.fan_speed_fraction is not None:
            parts = [dict(p) for p in geo.get("parts") or [] if isinstance(p, Mapping)]
            fans = [p for p in parts if p.get("role") == "fan"]
            if not fans:
                raise ConfigError(f"sweep point {self.name}: fan_speed_fraction is varied but the base case has no "
                                  "part with role: fan")
            for p in fans:
                p["fan"] = dict(p.get("fan") or {}, speed_fraction=self.fan_speed_fraction)
            geo["parts"] = parts
        raw["geometry"] = geo
        raw["straight"] = self.straight
        if self.straight and self.posed:
            raw["straight_pose"] = "turn"
        return raw


@dataclass(frozen=True, slots=True, kw_only=True)
class SweepSpec:
    """A validated sweep spec (see :func:`load_sweep`)."""

    name: str
    source: Path | None
    base_raw: Mapping[str, Any]  #: the base case mapping with overrides applied (relative paths as given)
    base_dir: Path  #: folder the base case's relative paths are resolved against
    direction: Direction
    load_model: LoadModel
    points: tuple[SweepPoint, ...]
    varied: tuple[str, ...]  #: sweep variables, in VARIABLES order
    mode: Literal["grid", "table", "lhs"]
    straight_reference: bool = True
    #: the references' pose: level (one per speed and ride heights, shared) or turn (one per corner point)
    straight_pose: Literal["level", "turn"] = "level"
    previews: bool = False
    solvers: tuple[str, ...] = ("openfoam",)
    n_procs: int = 1
    input_files: Mapping[str, str] = field(default_factory=dict)  #: referenced file -> sha256
    slurm: SlurmSpec = field(default_factory=SlurmSpec)

    @classmethod
    def from_yaml(cls, path: str | Path) -> SweepSpec:
        p = Path(path)
        return cls.from_mapping(load_yaml(p), p.parent.resolve(), source=p.resolve())

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any], spec_dir: Path, source: Path | None = None) -> SweepSpec:
        check_keys(data, "sweep", required=("name", "base", "points"), optional=SWEEP_KEYS)
        name = check_name(data["name"], "name")
        base = data["base"]
        if isinstance(base, str):
            bpath = resolve_path(base, "base", spec_dir)
            base_raw: dict[str, Any] = load_yaml(bpath)
            base_dir = bpath.parent
        elif isinstance(base, Mapping):
            base_raw = copy.deepcopy(dict(base))
            base_dir = spec_dir
        else:
            raise ConfigError(f"base = {base!r}: must be a case YAML path (relative to the sweep file) or a mapping")
        over = data.get("overrides") or {}
        if not isinstance(over, Mapping):
            raise ConfigError(f"overrides = {over!r}: must be a mapping merged into the base case")
        for k in ("name", "operating_point", "straight"):
            if k in over:
                raise ConfigError(f"overrides.{k}: set by the sweep itself (points give the operating point)")
        base_raw = _deep_merge(base_raw, over)
        of_raw = base_raw.get("openfoam") or {}
        if not isinstance(of_raw, Mapping):
            raise ConfigError(f"base case (with overrides): openfoam = {of_raw!r}: must be a mapping")
        of = dict(of_raw)
        of.setdefault("geometry", "transform")  # design-frame parts posed by Allrun: cases share geometry
        base_raw["openfoam"] = of
        base_raw["name"] = name
        try:
            cfg = CaseConfig.from_mapping(base_raw, base_dir)
        except ConfigError as exc:
            raise ConfigError(f"base case (with overrides): {exc}") from None
        if cfg.geometry.empty:
            raise ConfigError("base case: geometry.empty is true; an aeromap needs a car")
        op = cfg.operating_point
        from ..geometry import point_ride_heights

        try:  # a CAD car without declared ride heights: the measured design ones, as csm case does
            rh_front, rh_rear = point_ride_heights(cfg)
        except CsmError as exc:
            raise type(exc)(f"base case: {exc}") from None
        defaults = {"radius_m": op.radius_m, "ride_height_front_m": quantize("ride_height_front_m", rh_front),
                    "ride_height_rear_m": quantize("ride_height_rear_m", rh_rear)}
        pts_raw = data["points"]
        check_keys(pts_raw, "points", optional=("grid", "table", "lhs"))
        modes = [k for k in ("grid", "table", "lhs") if k in pts_raw]
        if len(modes) != 1:
            raise ConfigError("points: give exactly one of grid (full factorial), table (CSV file) or lhs "
                              "(Latin hypercube)")
        mode: Literal["grid", "table", "lhs"] = "grid" if "grid" in pts_raw else ("table" if "table" in pts_raw else "lhs")
        if mode == "grid":
            rows = grid_rows(pts_raw["grid"])
        elif mode == "table":
            rows = table_rows(pts_raw["table"], spec_dir)
        else:
            rows = lhs_rows(pts_raw["lhs"])
        varied = tuple(k for k in (*VARIABLES, "direction") if any(k in r for r in rows))
        points = _resolve_points(rows, defaults, op.speed_m_s, op.lateral_accel_g, varied)
        ref, ref_pose = _straight_reference(data.get("straight_reference", True))
        return cls(name=name, source=source, base_raw=base_raw, base_dir=base_dir, direction=op.direction,
                   load_model=op.load_model, points=points, varied=varied, mode=mode,
                   straight_reference=ref, straight_pose=ref_pose,
                   previews=get_bool(data, "previews", "", False), solvers=cfg.solvers, n_procs=cfg.openfoam.n_procs,
                   input_files=_input_files(base_raw, base_dir),
                   slurm=SlurmSpec.from_mapping(data.get("slurm") or {}, default_ntasks=cfg.openfoam.n_procs))

    def straight_point(self, speed_m_s: float, ride_height_front_m: float, ride_height_rear_m: float,
                       fan_speed_fraction: float | None = None) -> SweepPoint:
        """The straight-line reference (same car, ride heights, speed and fan speed; no offsets) of a cornering point.

        *fan_speed_fraction* is the corner's when the sweep varies it (None: the base case's, and the name and hash
        of a reference without it): a corner with the fan off is compared with the straight line with the fan off.
        """
        vals = {"speed_m_s": quantize("speed_m_s", speed_m_s),
                "ride_height_front_m": quantize("ride_height_front_m", ride_height_front_m),
                "ride_height_rear_m": quantize("ride_height_rear_m", ride_height_rear_m)}
        if fan_speed_fraction is not None:
            vals["fan_speed_fraction"] = quantize("fan_speed_fraction", fan_speed_fraction)
        radius = float(self.base_raw["operating_point"]["radius_m"])  # unused by a straight case; fixed for the hash
        return SweepPoint(name=case_name("s", vals), straight=True, radius_m=radius, speed_m_s=vals["speed_m_s"],
                          ride_height_front_m=vals["ride_height_front_m"], ride_height_rear_m=vals["ride_height_rear_m"],
                          fan_speed_fraction=vals.get("fan_speed_fraction"), given=tuple(vals))

    def posed_straight_point(self, corner: SweepPoint, speed_m_s: float) -> SweepPoint:
        """The straight-line reference posed as *corner*'s turn (its roll, steer, sideslip and offsets, its ride
        heights and speed; ``straight_pose: turn``): the change against it is the curved flow's alone. Named after
        the corner (``c_...`` -> ``t_...``, the same length)."""
        return SweepPoint(name="t" + corner.name[1:], straight=True, posed=True, radius_m=corner.radius_m,
                          speed_m_s=quantize("speed_m_s", speed_m_s), ride_height_front_m=corner.ride_height_front_m,
                          ride_height_rear_m=corner.ride_height_rear_m, extra_yaw_rad=corner.extra_yaw_rad,
                          extra_roll_rad=corner.extra_roll_rad, extra_steer_rad=corner.extra_steer_rad,
                          direction=corner.direction, fan_speed_fraction=corner.fan_speed_fraction, given=corner.given)

    def point_direction(self, pt: SweepPoint) -> Direction:
        """The turn direction of a point (its own, else the base case's)."""
        return pt.direction or self.direction

    def point_case(self, pt: SweepPoint) -> dict[str, Any]:
        return pt.case_mapping(self.base_raw, self.direction, self.load_model)

    def point_hash(self, pt: SweepPoint) -> str:
        """sha256 of everything that decides the point's case files."""
        blob = {"csm_version": csm_version, "writer": writer_fingerprint(), "files": dict(self.input_files),
                "case": self.point_case(pt),
                "extra_rad": [pt.extra_yaw_rad, pt.extra_roll_rad, pt.extra_steer_rad], "previews": self.previews}
        return hashlib.sha256(json.dumps(blob, sort_keys=True, default=str).encode()).hexdigest()




def _straight_reference(v: Any) -> tuple[bool, Literal["level", "turn"]]:
    """``straight_reference``: true / level (a level reference per speed and ride heights), turn (one per corner
    point, posed as it), false (none)."""
    if v is None or v is True or v == "level":
        return True, "level"
    if v == "turn":
        return True, "turn"
    if v is False:
        return False, "level"
    raise ConfigError(f"straight_reference = {v!r}: must be true (or level: level references shared by speed and ride "
                      "heights), turn (a reference per corner point, posed as its turn) or false (none)")


def load_sweep(path: str | Path) -> SweepSpec:
    """Read and validate a sweep spec YAML (errors name the key)."""
    return SweepSpec.from_yaml(path)


def _deep_merge(base: Mapping[str, Any], over: Mapping[str, Any]) -> dict[str, Any]:
    out = copy.deepcopy(dict(base))
    for k, v in over.items():
        if isinstance(v, Mapping) and isinstance(out.get(k), Mapping):
            out[k] = _deep_merge(out[k], v)
        else:
            out[k] = copy.deepcopy(v)
    return out


def _resolve_points(rows: Sequence[Mapping[str, Any]], defaults: Mapping[str, float], base_speed: float | None,
                    base_lat: float | None, varied: Sequence[str]) -> tuple[SweepPoint, ...]:
    """Fill each row from the base case; two of radius/speed/lateral acceleration define a turn."""
    pts: list[SweepPoint] = []
    seen: dict[str, Mapping[str, float]] = {}
    for row in rows:
        op_given = [k for k in ("radius_m", "speed_m_s", "lateral_accel_g") if k in row]
        if len(op_given) == 3:
            raise ConfigError("points: radius_m, speed_m_s and lateral_accel_g all given; give two at most "
                              "(ay = V^2/(g R) fixes the third)")
        speed = row.get("speed_m_s")
        lat = row.get("lateral_accel_g")
        if "radius_m" in row:
            radius = row["radius_m"]
        elif speed is not None and lat is not None:
            radius = quantize("radius_m", speed * speed / (lat * GRAVITY_M_S2))
        else:
            radius = defaults["radius_m"]
        if speed is not None and lat is not None:
            lat = None  # radius derived from both: drive by speed
        if speed is None and lat is None:
            speed, lat = base_speed, base_lat
        resolved: dict[str, Any] = {
            "radius_m": radius, "speed_m_s": speed, "lateral_accel_g": lat,
            "ride_height_front_m": row.get("ride_height_front_m", defaults["ride_height_front_m"]),
            "ride_height_rear_m": row.get("ride_height_rear_m", defaults["ride_height_rear_m"]),
            "extra_yaw_deg": row.get("extra_yaw_deg", 0.0), "extra_roll_deg": row.get("extra_roll_deg", 0.0),
            "extra_steer_deg": row.get("extra_steer_deg", 0.0), "direction": row.get("direction"),
            "fan_speed_fraction": row.get("fan_speed_fraction")}
        # the name holds every swept variable (blank table cells: the base value), so all rows share one scheme
        name = case_name("c", {k: v for k, v in resolved.items() if k in varied and v is not None})
        if name in seen and dict(seen[name]) != dict(row):
            raise ConfigError(f"points: {dict(row)} and {dict(seen[name])} give the same case name {name}")
        if name in seen:
            raise ConfigError(f"points: point {dict(row)} is given twice")
        seen[name] = row
        pts.append(SweepPoint(
            name=name, radius_m=radius, speed_m_s=speed, lateral_accel_g=lat,
            ride_height_front_m=row.get("ride_height_front_m", defaults["ride_height_front_m"]),
            ride_height_rear_m=row.get("ride_height_rear_m", defaults["ride_height_rear_m"]),
            extra_yaw_rad=math.radians(row.get("extra_yaw_deg", 0.0)),
            extra_roll_rad=math.radians(row.get("extra_roll_deg", 0.0)),
            extra_steer_rad=math.radians(row.get("extra_steer_deg", 0.0)), direction=row.get("direction"),
            fan_speed_fraction=row.get("fan_speed_fraction"),
            given=tuple(k for k in (*VARIABLES, "direction") if k in row)))
    return tuple(pts)


def _input_files(raw: Mapping[str, Any], base_dir: Path) -> dict[str, str]:
    """sha256 of every file the base case reads (vehicle YAML, tyre file, geometry parts)."""
    out: dict[str, str] = {}
    veh = raw.get("vehicle")
    tyre_base = base_dir
    vraw: Mapping[str, Any] = {}
    if isinstance(veh, str):
        vp = (base_dir / veh).resolve()
        out["vehicle"] = sha256_file(vp)
        vraw = load_yaml(vp)
        tyre_base = vp.parent
    elif isinstance(veh, Mapping):
        vraw = veh
    ty = vraw.get("tyre")
    tf = ty if isinstance(ty, str) else (ty.get("file") if isinstance(ty, Mapping) else None)
    if isinstance(tf, str):
        out["tyre"] = sha256_file((tyre_base / tf).resolve())
    for part in (raw.get("geometry") or {}).get("parts") or []:
        out[f"part:{part['name']}"] = sha256_file((base_dir / part["file"]).resolve())
    return out


