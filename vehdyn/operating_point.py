"""The operating point section of a case YAML, and loading (vehicle, operating point) from a case."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .config import as_float, check_keys, get_choice, load_yaml
from .errors import ConfigError
from .steady import Direction, LoadModel, SteadyState, solve
from .vehicle import Vehicle, load_vehicle

OP_KEYS = ("radius_m", "speed_m_s", "lateral_accel_g", "direction", "load_model")


@dataclass(frozen=True, slots=True, kw_only=True)
class OperatingPoint:
    """A steady turn: radius, one of speed or lateral acceleration, direction, load model."""

    radius_m: float
    speed_m_s: float | None = None
    lateral_accel_g: float | None = None
    direction: Direction = "left"
    load_model: LoadModel = "bicycle"

    def __post_init__(self) -> None:
        as_float(self.radius_m, "operating_point.radius_m", lo=0.0, lo_open=True, hi=1e6, unit="m")
        if (self.speed_m_s is None) == (self.lateral_accel_g is None):
            raise ConfigError("operating_point: give exactly one of speed_m_s or lateral_accel_g")
        if self.speed_m_s is not None:
            as_float(self.speed_m_s, "operating_point.speed_m_s", lo=0.0, lo_open=True, hi=150.0, unit="m/s")
        if self.lateral_accel_g is not None:
            as_float(self.lateral_accel_g, "operating_point.lateral_accel_g", lo=0.0, lo_open=True, unit="G")

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any], where: str = "operating_point") -> OperatingPoint:
        check_keys(data, where, required=("radius_m",), optional=OP_KEYS)

        def opt(k: str) -> float | None:
            return None if data.get(k) is None else as_float(data[k], f"{where}.{k}")

        return cls(
            radius_m=as_float(data["radius_m"], f"{where}.radius_m"),
            speed_m_s=opt("speed_m_s"), lateral_accel_g=opt("lateral_accel_g"),
            direction=get_choice(data, "direction", where, ("left", "right"), "left"),
            load_model=get_choice(data, "load_model", where, ("bicycle", "four_wheel"), "bicycle"),
        )

    def to_mapping(self) -> dict[str, Any]:
        d: dict[str, Any] = {"radius_m": self.radius_m, "direction": self.direction, "load_model": self.load_model}
        if self.speed_m_s is not None:
            d["speed_m_s"] = self.speed_m_s
        else:
            d["lateral_accel_g"] = self.lateral_accel_g
        return d

    def solve(self, veh: Vehicle, *, log_warnings: bool = True) -> SteadyState:
        """The constant-aero steady turn (:func:`vehdyn.steady.solve`; the CFD pose uses this one)."""
        return solve(veh, self.radius_m, speed_m_s=self.speed_m_s, lateral_accel_g=self.lateral_accel_g,
                     direction=self.direction, load_model=self.load_model, log_warnings=log_warnings)

    def solve_coupled(self, veh: Vehicle) -> SteadyState:
        """The steady turn with the pose ⇄ aero coupling (:func:`vehdyn.coupled.solve_coupled`)."""
        from .coupled import solve_coupled

        return solve_coupled(veh, self.radius_m, speed_m_s=self.speed_m_s, lateral_accel_g=self.lateral_accel_g,
                             direction=self.direction, load_model=self.load_model)


#: the top-level keys of a cornering case file (cfdsetup's schema uses this one list; csm solve checks it too)
CASE_TOP_KEYS = ("name", "description", "operating_point", "vehicle", "straight", "straight_pose", "geometry", "domain",
                 "mesh", "solvers", "openfoam", "starccm", "reference")


def load_case_vehicle(path: str | Path) -> tuple[dict[str, Any], Vehicle, OperatingPoint | None]:
    """Read a case (or lap, or vehicle) YAML: returns (raw mapping, vehicle, operating point or None).

    Only the ``vehicle`` and ``operating_point`` sections are validated here; the other sections
    belong to the tool that reads them (cfdsetup, the lap simulator) and are checked there. A file
    that is itself a vehicle (has ``mass_kg``) is accepted too.
    """
    p = Path(path)
    data = load_yaml(p)
    if "mass_kg" in data:
        return data, Vehicle.from_mapping(data, p.parent), None
    if "vehicle" not in data:
        raise ConfigError(f"{p}: no 'vehicle' key (a vehicle YAML path or mapping)")
    if "operating_point" in data:  # a case file: its keys are the case schema's (a lap file has events instead)
        check_keys(data, str(p), optional=CASE_TOP_KEYS)
    veh = load_vehicle(data["vehicle"], p.parent, "vehicle")
    op = OperatingPoint.from_mapping(data["operating_point"]) if "operating_point" in data else None
    return data, veh, op
