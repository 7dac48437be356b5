"""The geometry pipeline: CAD files (or the demo car) -> checked, repaired, design-frame parts with measured wheels.

:func:`prepare_geometry` reads every part, checks the size (unit), checks every surface at once
(:mod:`cfdsetup.surfaces`; repairs on request), measures the wheels, applies the declared or inferred
CAD frame, checks the wheels and the design ride heights against the vehicle and the case YAML and
grows the wheels into the ground for the contact patch (:mod:`cfdsetup.cad`). No files written.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
import trimesh

from vehdyn.errors import GeometryError

from .cad import (
    WheelGeometry,
    check_ride_heights,
    check_wheels,
    design_wheels,
    frame_matrix,
    infer_frame,
    measure_ride_heights,
    measure_wheel,
    sink_wheel,
)
from .surfaces import RepairRecord, Vec3, check_surfaces, refuse_surfaces, repair_part
from .surfaces import vec3 as _t3

if TYPE_CHECKING:  # pragma: no cover - typing only
    from vehdyn.vehicle import Vehicle

    from .config import CaseConfig, GeometrySpec

#: bounding-box diagonal of a Formula Student car [m]: outside it, a part's unit is wrong
CAR_DIAGONAL_RANGE_M = (1.0, 12.0)


@dataclass(frozen=True, slots=True)
class CadGeometry:
    """The car in the design frame, checked against the vehicle, with what was measured and changed."""

    parts: dict[str, tuple[str, trimesh.Trimesh]]  #: {name: (role, mesh)} in the design frame [m]
    wheels: dict[str, WheelGeometry]  #: by role, design frame, after the contact sink
    frame_source: str  #: "declared" | "auto" | "demo"
    origin_m: Vec3  #: CAD coordinates of the design origin [m]
    forward: str
    design_ride_height_m: tuple[float, float]  #: (front, rear) used for the pose
    design_ride_height_measured_m: tuple[float | None, float | None]
    design_ride_height_source: tuple[str, str]  #: "measured" | "declared" | "demo" per axle
    repairs: tuple[RepairRecord, ...]
    sink_m: dict[str, float]  #: radial growth applied to each wheel for the contact patch [m]
    #: refinement zones that move with a part, {name: (part, closed mesh)} in the design frame [m]
    #: (the demo wings' slots); posed with their part and refined inside (mesh.slot_level_increment)
    zones: dict[str, tuple[str, trimesh.Trimesh]] = field(default_factory=dict)

    def to_dict(self) -> dict[str, object]:
        return {"frame": {"source": self.frame_source, "origin_m": list(self.origin_m), "forward": self.forward},
                "design_ride_height_m": {"front": self.design_ride_height_m[0], "rear": self.design_ride_height_m[1],
                                         "measured_front": self.design_ride_height_measured_m[0],
                                         "measured_rear": self.design_ride_height_measured_m[1],
                                         "source": list(self.design_ride_height_source)},
                "wheels": {w.name: w.to_dict() for w in self.wheels.values()},
                "wheel_sink_applied_m": dict(self.sink_m),
                "repairs": [r.to_dict() for r in self.repairs if r.actions]}


def load_part(path: str | object, unit_m: float, name: str) -> trimesh.Trimesh:
    """Read one STL (ASCII or binary) or OBJ file, vertices merged, scaled to metres (CAD axes)."""
    try:
        m = trimesh.load(str(path), force="mesh", process=True)
    except Exception as exc:  # trimesh raises many types on bad files
        raise GeometryError(f"geometry part {name}: cannot read {path} ({exc})") from None
    if not isinstance(m, trimesh.Trimesh) or len(m.faces) == 0:
        raise GeometryError(f"geometry part {name}: {path} holds no triangles")
    m.apply_scale(unit_m)
    return m


def _check_size(parts: Mapping[str, trimesh.Trimesh]) -> None:
    allb = np.vstack([m.bounds for m in parts.values()])
    size = float(np.linalg.norm(allb.max(axis=0) - allb.min(axis=0)))
    lo, hi = CAR_DIAGONAL_RANGE_M
    if not lo <= size <= hi:
        raise GeometryError(f"geometry.parts[].unit: the car's bounding-box diagonal is {size:.4g} m, outside [{lo:g}, "
                            f"{hi:g}] m for a Formula Student car: check each part's 'unit' (m, mm, cm, in)")


def prepare_geometry(spec: GeometrySpec, veh: Vehicle, *, repair: bool | None = None) -> CadGeometry:
    """Load (or build), check, repair, frame and measure the car; no files written.

    Parameters
    ----------
    spec : the validated ``geometry`` section
    veh : the vehicle (wheelbase, tracks, loaded radius to check the wheels against)
    repair : override ``geometry.repair`` (``csm case --repair``)

    Raises
    ------
    GeometryError
        one line naming the field or part, the measured and the expected value, and the likely cause.
    """
    from .config import UNITS_M, WHEEL_ROLES
    from .democar import build_demo_car, build_demo_slot_zones, demo_radiator_cores

    do_repair = spec.repair if repair is None else repair
    repairs: list[RepairRecord] = []
    if spec.demo:
        demo = build_demo_car(veh, spec.design_ride_height_front_m, spec.design_ride_height_rear_m, spec.wheel_sink_m)
        if spec.demo_radiators is not None:
            demo = {**demo, **demo_radiator_cores(veh, spec.design_ride_height_front_m, spec.design_ride_height_rear_m)}
        refuse_surfaces(check_surfaces({n: m for n, (_, m) in demo.items()}))
        measured_demo = {n: measure_wheel(n, r, m) for n, (r, m) in demo.items() if r in WHEEL_ROLES}
        wheels = {w.role: w for w in design_wheels(measured_demo, np.eye(4)).values()}
        check_wheels(wheels, wheelbase_m=veh.wheelbase_m, track_front_m=veh.track_front_m, track_rear_m=veh.track_rear_m,
                     loaded_radius_m=veh.loaded_radius_m, sink_allowance_m=spec.wheel_sink_m, frame_auto=False)
        # the demo car is drawn on its ride-height line: measured like a CAD car, it must give the declared heights
        measured_rh = measure_ride_heights({n: m for n, (r, m) in demo.items() if r in ("body", "aero")}, veh.wheelbase_m)
        used_rh = check_ride_heights(measured_rh, (spec.design_ride_height_front_m, spec.design_ride_height_rear_m),
                                     "demo car's body/aero parts")
        src = tuple("measured" if m is not None else "demo" for m in measured_rh)
        return CadGeometry(parts=demo, wheels=wheels, frame_source="demo", origin_m=(0.0, 0.0, 0.0), forward="+x",
                           design_ride_height_m=used_rh, design_ride_height_measured_m=measured_rh,
                           design_ride_height_source=(src[0], src[1]), repairs=(), sink_m={},
                           zones=build_demo_slot_zones(veh, spec.design_ride_height_front_m, spec.design_ride_height_rear_m))
    roles = {p.name: p.role for p in spec.parts}
    cad = {p.name: load_part(p.path, UNITS_M[p.unit], p.name) for p in spec.parts if p.path is not None}
    _check_size(cad)
    issues = check_surfaces(cad)
    if issues and do_repair:
        bad = sorted({i.part for i in issues})
        for n in bad:
            cad[n], rec = repair_part(n, cad[n])
            repairs.append(rec)
        refuse_surfaces(check_surfaces({n: cad[n] for n in bad}), repaired=True)
    else:
        refuse_surfaces(issues)
    wheels_cad = {n: measure_wheel(n, roles[n], cad[n]) for n in cad if roles[n] in WHEEL_ROLES}
    if spec.frame_auto:
        origin, forward = infer_frame(wheels_cad, cad)
        source = "auto"
    else:
        origin, forward, source = spec.origin_m, spec.forward, "declared"
    mat = frame_matrix(origin, forward)
    design: dict[str, tuple[str, trimesh.Trimesh]] = {}
    for n, m in cad.items():
        d = m.copy()
        d.apply_transform(mat)
        design[n] = (roles[n], d)
    wd = design_wheels(wheels_cad, mat)
    wheels = {w.role: w for w in wd.values()}
    if source == "auto":
        for r in ("wheel_FL", "wheel_RL"):
            if wheels[r].centre_m[1] < 0:
                raise GeometryError(f"geometry part {wheels[r].name}: role {r} but the wheel is on the car's right (frame: "
                                    "auto found the forward axis from the axles): swap the _L / _R roles")
    check_wheels(wheels, wheelbase_m=veh.wheelbase_m, track_front_m=veh.track_front_m, track_rear_m=veh.track_rear_m,
                 loaded_radius_m=veh.loaded_radius_m, sink_allowance_m=spec.wheel_sink_m, frame_auto=source == "auto",
                 origin_m=origin, forward=forward)
    ref_names = spec.ride_height_parts or tuple(n for n, (r, _) in design.items() if r in ("body", "aero"))
    reference = ("parts " + ", ".join(ref_names)) if spec.ride_height_parts else "body/aero parts"
    measured = measure_ride_heights({n: design[n][1] for n in ref_names}, veh.wheelbase_m)
    declared = (spec.design_ride_height_front_m if spec.design_ride_height_declared[0] else None,
                spec.design_ride_height_rear_m if spec.design_ride_height_declared[1] else None)
    used = check_ride_heights(measured, declared, reference)
    sources = tuple("measured" if m is not None else "declared" for m in measured)
    sinks: dict[str, float] = {}
    for r, w in list(wheels.items()):
        m2, grow = sink_wheel(design[w.name][1], w, spec.wheel_sink_m)
        if grow > 0.0:
            design[w.name] = (r, m2)
            wheels[r] = WheelGeometry(w.name, r, w.centre_m, w.axis, w.radius_m + grow, w.width_m)
        sinks[w.name] = grow
    return CadGeometry(parts=design, wheels=wheels, frame_source=source, origin_m=_t3(origin), forward=forward,
                       design_ride_height_m=used, design_ride_height_measured_m=measured,
                       design_ride_height_source=(sources[0], sources[1]), repairs=tuple(repairs), sink_m=sinks)


def point_ride_heights(cfg: CaseConfig) -> tuple[float, float]:
    """(front, rear) ride heights a case is posed at when a sweep point does not set them [m].

    Declared ride heights as they are; for a CAD car, an undeclared one is its design ride height
    measured from the CAD (as :func:`cfdsetup.case.prepare_case` does).
    """
    g = cfg.geometry
    if g.demo or g.empty or all(g.ride_height_declared):
        return g.ride_height_front_m, g.ride_height_rear_m
    measured = prepare_geometry(g, cfg.vehicle).design_ride_height_m
    return (g.ride_height_front_m if g.ride_height_declared[0] else measured[0],
            g.ride_height_rear_m if g.ride_height_declared[1] else measured[1])
