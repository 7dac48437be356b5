"""The prepared case: what the solver writers (OpenFOAM, STAR-CCM+) and the previews read.

A leaf module (it imports no writer), so :mod:`cfdsetup.case` (which builds a :class:`CaseContext`)
and the writers that read one (:mod:`cfdsetup.openfoam`, :mod:`cfdsetup.starccm`,
:mod:`cfdsetup.preview`) do not import each other.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import trimesh

from vehdyn.steady import SteadyState

from .config import CaseConfig
from .domain import GroundGap, Sector, WakeZone
from .pose import Pose

if TYPE_CHECKING:  # pragma: no cover - typing only
    from .cad import Clearance
    from .geometry import CadGeometry
    from .porous import FanZone, RadiatorZone


@dataclass(frozen=True, slots=True)
class PartMesh:
    """One posed part of the car with its refinement levels."""

    name: str
    role: str
    mesh: trimesh.Trimesh  #: in the lab frame
    level: int  #: surface refinement level (the finest, for mesh.parts: [min, max])
    feature_level: int
    level_min: int | None = None  #: coarsest surface level (mesh.parts: [min, max]); None: the same as level


@dataclass(frozen=True, slots=True)
class CaseContext:
    """Everything a solver writer needs, validated and derived (SI, lab frame); built by :func:`cfdsetup.case.prepare_case`."""

    cfg: CaseConfig
    steady: SteadyState | None  #: None for a straight-line case
    speed_m_s: float
    radius_m: float  #: 0 for straight
    omega_z_rad_s: float  #: signed yaw rate about +z
    design_parts: dict[str, tuple[str, trimesh.Trimesh]]  #: {name: (role, mesh in the design frame, metres)}
    parts: list[PartMesh]  #: posed, lab frame
    pose: Pose
    sector: Sector
    zones: list[WakeZone]
    boxes: list[dict[str, Any]]
    car_length_m: float
    car_width_m: float
    car_height_m: float
    q_pa: float  #: 1/2 rho (Omega R)^2
    cad: CadGeometry | None = None  #: the car as checked and measured (None: an empty domain)
    clearances: tuple[Clearance, ...] = ()  #: minimum ground clearance of every posed part
    ride_height_m: tuple[float, float] = (0.0, 0.0)  #: (front, rear) ride heights the car is posed at [m]
    radiators: tuple[RadiatorZone, ...] = ()  #: posed radiator cores (role: radiator, or the demo car's)
    fans: tuple[FanZone, ...] = ()  #: posed fan discs (role: fan)
    ground_gaps: tuple[GroundGap, ...] = ()  #: ground-gap refinement boxes (a straight twin's: its turn's levels at least)
    posed_state: SteadyState | None = None  #: a straight case posed as its turn (straight_pose: turn): the turn's state
