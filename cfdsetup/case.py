"""Build a complete cornering CFD case from a validated CaseConfig (the orchestrator).

Flow: operating point (vehdyn.steady) -> parts in the design frame (demo car or files) -> pose
(cfdsetup.pose) -> domain and refinement (cfdsetup.domain) -> OpenFOAM case, STAR-CCM+ macro,
previews -> manifest.json. Everything is written into a temporary sibling folder and moved into
place at the end: a failure leaves no half case, and an existing case is replaced only with force.
"""

from __future__ import annotations

import json
import logging
import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from trimesh.transformations import transform_points

from vehdyn import __version__ as csm_version
from vehdyn.constants import GRAVITY_M_S2
from vehdyn.errors import ConfigError, GeometryError, GroundIntersectionError
from vehdyn.fsutil import atomic_dir, sha256_file

from .cad import clearance
from .config import SPRUNG_ROLES, ZONE_ROLES, CaseConfig, MeshSpec, car_length_m
from .context import CaseContext, PartMesh
from .domain import GroundGap, WakeZone, build_sector, ground_gap_boxes, wake_zones
from .geometry import prepare_geometry
from .numerics import case_layers, case_part_layers
from .openfoam import NU_AIR_M2_S, OpenFOAMInputs, write_openfoam_case
from .porous import FanZone, RadiatorZone, check_zone_placement, fan_zone, foam_fan, foam_radiator, radiator_zone
from .pose import compute_pose
from .summary import summary_text

if TYPE_CHECKING:  # pragma: no cover - typing only
    from vehdyn.steady import SteadyState

    from .pose import Pose

log = logging.getLogger(__name__)
WHEEL_WIDTH_DEFAULT_M = 0.19


def prepare_case(cfg: CaseConfig, *, extra_yaw_rad: float = 0.0, extra_roll_rad: float = 0.0,
                 extra_steer_rad: float = 0.0) -> CaseContext:
    """Solve, pose and size everything; no files written."""
    veh = cfg.vehicle
    op = cfg.operating_point
    g = cfg.geometry
    if cfg.straight:
        st = None
        v = op.speed_m_s if op.speed_m_s is not None else math.sqrt(float(op.lateral_accel_g or 0.0) * GRAVITY_M_S2 * op.radius_m)
        radius = 0.0
    else:
        st = op.solve(veh)  # logs its own warnings (saturation, lifted wheels); logging them here printed each twice
        v = float(st["speed_m_s"])
        radius = op.radius_m
    cadg = None if g.empty else prepare_geometry(g, veh)
    design = cadg.parts if cadg is not None else {}
    dfr, drr = cadg.design_ride_height_m if cadg is not None else (g.design_ride_height_front_m, g.design_ride_height_rear_m)
    # a ride height not declared is the design one (measured from the CAD when that was not declared either)
    rhf = g.ride_height_front_m if g.ride_height_declared[0] else dfr
    rhr = g.ride_height_rear_m if g.ride_height_declared[1] else drr
    roles = {n: r for n, (r, _) in design.items()}
    # a straight case posed as its turn takes the turn's roll, steer and sideslip, and so its warnings (a saturated
    # turn's pose is a saturated pose); a level twin only borrows the turn's gap levels, silently. straight_pose is
    # ignored for a turn
    pose_as_turn = cfg.straight and cfg.straight_pose == "turn"

    def pose_of(steady: SteadyState | None, straight: bool) -> Pose:
        return compute_pose(veh, steady, roles, ride_height_front_m=rhf, ride_height_rear_m=rhr,
                            design_ride_height_front_m=dfr, design_ride_height_rear_m=drr,
                            roll_centre_height_m=g.roll_centre_height_m, straight=straight, speed_m_s=v,
                            extra_yaw_rad=extra_yaw_rad, extra_roll_rad=extra_roll_rad, extra_steer_rad=extra_steer_rad,
                            wheels=cadg.wheels if cadg is not None else None, wheel_width_m=WHEEL_WIDTH_DEFAULT_M,
                            twin_direction_sign=1 if op.direction == "left" else -1,
                            pose_as_turn=straight and pose_as_turn)

    turn_state = (op.solve(veh, log_warnings=pose_as_turn) if cfg.straight and (design or pose_as_turn) else None)
    posed_by = turn_state if pose_as_turn else None
    posed_in = st if st is not None else posed_by  # the state the car is posed in (None: a level straight case)
    pose = pose_of(posed_in, cfg.straight)
    part_levels = {n: (lo, hi) for n, lo, hi in cfg.mesh.part_levels}
    unknown = sorted(set(part_levels) - set(design))
    if unknown:
        raise ConfigError(f"mesh.parts.{unknown[0]}: no such part; parts: {', '.join(sorted(design)) or '(none)'}")
    mesh = cfg.mesh
    posed: list[PartMesh] = []
    for name, (role, m) in design.items():
        pm = m.copy()
        pm.apply_transform(pose.matrices[name])
        if role in SPRUNG_ROLES and float(pm.bounds[0, 2]) <= 0.0:
            roll_deg = math.degrees((float(posed_in["roll_rad"]) if posed_in is not None else 0.0) + extra_roll_rad)
            raise GroundIntersectionError(f"geometry part {name} intersects the ground by {-1000 * float(pm.bounds[0, 2]):.1f} mm "
                                          f"at ride heights {1000 * rhf:.1f}/{1000 * rhr:.1f} mm "
                                          f"(front/rear) and roll {roll_deg:.3f} deg")
        # aero level for cores and fan discs too: a 30 mm core needs a few cells through its thickness
        level = mesh.wheel_level if role.startswith("wheel") else (mesh.body_level if role == "body" else mesh.aero_level)
        lo_lv, hi_lv = part_levels.get(name, (level, level))
        posed.append(PartMesh(name, role, pm, hi_lv, mesh.feature_level, lo_lv if lo_lv != hi_lv else None))
    radiators, fans = _cooling_zones(cfg, posed, pose.heading)
    # a straight twin's ground-gap boxes get at least its turn's levels: the turn's roll lowers the front
    # wing (demo car, skidpad: 22.9 mm against the twin's 35 mm), which asks one level more; without this
    # the twin's wing had the coarser gap mesh and the comparison mixed mesh with flow
    floor_levels = {}
    if cfg.straight and design:
        assert turn_state is not None
        turn = pose_of(turn_state, False)
        floor_levels = {gg.part: gg.level for gg in ground_gaps(
            [(p.name, p.role, transform_points(design[p.name][1].vertices, turn.matrices[p.name])) for p in posed], mesh)}
    # the gap's cells: the part's surface level, or its ground-gap box where that is finer
    gap_list = ground_gaps([(p.name, p.role, p.mesh.vertices) for p in posed], mesh, floor_levels)
    gaps = {g.part: g for g in gap_list}

    def gap_cell(p: PartMesh) -> tuple[float, str]:
        surface = mesh.background_cell_m / 2**p.level
        g = gaps.get(p.name)
        if g is not None and g.cell_m < surface:
            return g.cell_m, f"its ground-gap box (level {g.level})"
        return surface, "its surface level"

    clear = tuple(clearance(p.name, p.role, p.mesh, pose.matrices[p.name], cell, cell_source=source)
                  for p in posed for cell, source in (gap_cell(p),))
    for c in clear:
        if c.warning:
            log.warning(c.warning)
    ext = np.vstack([m.bounds for _, m in design.values()]) if design else np.array([[-2.5, -0.7, 0.0], [0.6, 0.7, 1.1]])
    lo_d, hi_d = ext.min(axis=0), ext.max(axis=0)
    car_len = float(hi_d[0] - lo_d[0])
    car_w = float(hi_d[1] - lo_d[1])
    car_h = float(hi_d[2])
    s = 1 if op.direction == "left" else -1
    # upstream/downstream lengths from the nose/tail (design frame: x forward, CG at x = -a); a straight twin
    # takes its turn's arc lengths, so both share domain lengths and refinement
    a_cg = veh.cg_to_front_m
    sector = build_sector(cfg.domain, radius, s, max(car_len, car_length_m(veh)), straight=cfg.straight,
                          front_m=max(0.0, float(hi_d[0]) + a_cg), rear_m=max(0.0, -a_cg - float(lo_d[0])),
                          twin_radius_m=op.radius_m if cfg.straight else None,
                          grid_offset_m=mesh.grid_offset_cells * mesh.background_cell_m)
    zones = wake_zones(sector, car_len, car_w / 2, car_h, mesh.wake_levels)
    zones += slot_zones(cadg.zones if cadg is not None else {}, posed, pose.matrices, mesh.slot_level_increment)
    boxes = []
    for p in posed:
        if p.role == "body":
            continue
        lo, hi = p.mesh.bounds
        pad = 0.08
        boxes.append({"name": f"box_{p.name}", "min": tuple(float(x) for x in lo - pad),
                      "max": tuple(float(x) for x in hi + pad), "level": max(mesh.near_level, p.level - 1)})
    allp = np.vstack([p.mesh.bounds for p in posed]) if posed else np.zeros((2, 3))
    if posed:
        boxes.append({"name": "box_car", "min": tuple(float(x) for x in allp[0] - 0.3),
                      "max": tuple(float(x) for x in allp[1] + np.array([0.3, 0.3, 0.3])), "level": mesh.near_level})
    boxes += [gg.box for gg in gap_list]
    for p in posed:
        inside = sector.contains(p.mesh.vertices[p.mesh.vertices[:, 2] >= 0.0])
        if not inside.all():
            raise GeometryError(f"geometry part {p.name} reaches outside the domain: enlarge domain.half_width_m / "
                                "height_m or check the part's unit")
    rho = veh.aero.air_density_kg_m3
    return CaseContext(cfg=cfg, steady=st, speed_m_s=v, radius_m=radius, omega_z_rad_s=pose.omega_z_rad_s,
                       design_parts=design, parts=posed, pose=pose, sector=sector, zones=zones, boxes=boxes,
                       car_length_m=car_len, car_width_m=car_w, car_height_m=car_h, q_pa=0.5 * rho * v * v,
                       cad=cadg, clearances=clear, ride_height_m=(rhf, rhr), radiators=radiators, fans=fans,
                       ground_gaps=tuple(gap_list),
                       posed_state=posed_by)


def slot_zones(design_zones: dict[str, tuple[str, Any]], posed: list[PartMesh], matrices: dict[str, Any],
               increment: int) -> list[WakeZone]:
    """Refinement zones that move with a part (the demo wings' slots), posed with it, refined to the part's
    surface level + *increment* (0: none); zones of parts not in the case are skipped."""
    if increment <= 0:
        return []
    levels = {p.name: p.level for p in posed}
    out = []
    for name, (part, m) in design_zones.items():
        if part in levels:
            z = m.copy()
            z.apply_transform(matrices[part])
            out.append(WakeZone(name, min(10, levels[part] + increment), z))
    return out


def _cooling_zones(cfg: CaseConfig, posed: list[PartMesh],
                   heading: tuple[float, float, float]) -> tuple[tuple[RadiatorZone, ...], tuple[FanZone, ...]]:
    """The posed radiator cores and fan discs, measured and checked (inside the car, clear of every part)."""
    specs = {p.name: (i, p) for i, p in enumerate(cfg.geometry.parts)}
    walls = {p.name: p.mesh for p in posed if p.role not in ZONE_ROLES}
    rearward = tuple(-x for x in heading)
    rads: list[RadiatorZone] = []
    fans: list[FanZone] = []
    for p in posed:
        if p.role not in ZONE_ROLES:
            continue
        check_zone_placement(p.name, p.mesh, walls)
        i, sp = specs.get(p.name, (-1, None))
        if p.role == "radiator":
            porous = sp.porous if sp is not None else cfg.geometry.demo_radiators
            if porous is None:  # pragma: no cover - the schema requires it
                raise ConfigError(f"{p.name}: a radiator needs a porous: block")
            where = f"geometry.parts[{i}].porous" if sp is not None else "geometry.demo_radiators.porous"
            rads.append(radiator_zone(p.name, p.mesh, porous, rearward, where))
        else:
            assert sp is not None and sp.fan is not None
            fans.append(fan_zone(p.name, p.mesh, sp.fan, rearward, f"geometry.parts[{i}].fan"))
    return tuple(rads), tuple(fans)


def ground_gaps(parts: list[tuple[str, str, Any]], mesh: MeshSpec, min_levels: dict[str, int] | None = None) -> list[GroundGap]:
    """Ground-gap refinement boxes for posed parts given as (name, role, lab-frame vertices)
    (mesh.ground_gap_cells across each low part's gap; *min_levels*: a level per part the box does not
    go below, e.g. a straight twin's turn's)."""
    return ground_gap_boxes([(n, r, np.asarray(v, dtype=float)) for n, r, v in parts],
                            mesh.background_cell_m, mesh.ground_gap_cells, body_level=mesh.underbody_gap_level,
                            min_levels=min_levels)


def manifest(ctx: CaseContext, root: Path) -> dict[str, Any]:
    cfg = ctx.cfg
    files = sorted(p for p in root.rglob("*") if p.is_file() and p.name != "manifest.json")
    st = ctx.steady.to_dict() if ctx.steady is not None else None
    layers = case_layers(ctx)
    bodies = {p.name for p in ctx.parts if p.role == "body"}
    return {
        "csm_version": csm_version,
        "case": cfg.name,
        "straight": cfg.straight,
        "straight_pose": cfg.straight_pose if cfg.straight else None,
        "inputs": _jsonable(cfg.raw),
        "vehicle": {"name": cfg.vehicle.name, "mass_kg": cfg.vehicle.mass_kg, "wheelbase_m": cfg.vehicle.wheelbase_m,
                    "front_weight_fraction": cfg.vehicle.front_weight_fraction, "tyre": cfg.vehicle.tyre.name},
        "operating_point": st,
        # a straight case posed as its turn: the turn's state it takes the roll, steer and sideslip from
        "straight_pose_state": ctx.posed_state.to_dict() if ctx.posed_state is not None else None,
        "speed_m_s": ctx.speed_m_s,
        "radius_m": ctx.radius_m,
        "omega_z_rad_s": ctx.omega_z_rad_s,
        "reference": {"area_m2": cfg.reference_area_m2, "length_m": cfg.reference_length_m,
                      "air_density_kg_m3": cfg.vehicle.aero.air_density_kg_m3, "dynamic_pressure_pa": ctx.q_pa,
                      "point_m": list(ctx.pose.reference_point_m), "path_tangent": list(ctx.pose.path_tangent),
                      "to_centre": list(ctx.pose.to_centre), "heading": list(ctx.pose.heading),
                      "wheelbase_m": cfg.vehicle.wheelbase_m, "cg_to_front_m": cfg.vehicle.cg_to_front_m,
                      "cg_to_rear_m": cfg.vehicle.cg_to_rear_m},
        "domain": {"span_deg": ctx.sector.span_deg, "r_in_m": ctx.sector.r_in_m, "r_out_m": ctx.sector.r_out_m,
                   "height_m": ctx.sector.height_m, "length_up_m": ctx.sector.length_up_m,
                   "length_down_m": ctx.sector.length_down_m,
                   "length_up_requested_m": ctx.sector.length_up_requested_m,
                   "length_down_requested_m": ctx.sector.length_down_requested_m,
                   "capped_by_max_angle": ctx.sector.capped or None, "grid_offset_m": ctx.sector.grid_offset_m},
        "mesh": {"preset": cfg.mesh.preset, "background_cell_m": cfg.mesh.background_cell_m, "layers": cfg.mesh.layers,
                 "layer_first_m": layers.first_m, "layer_total_m": layers.total_m, "layer_expansion": layers.expansion,
                 "yplus_target": layers.yplus_target, "wall_treatment": "wall functions (nutUSpaldingWallFunction)",
                 "layer_final_fraction": cfg.mesh.layer_final_thickness, "aero_layers": cfg.mesh.aero_layers,
                 "slot_zones": {z.name: {"level": z.level, "cell_m": cfg.mesh.background_cell_m / 2**z.level}
                                for z in ctx.zones if z.name.startswith("slot_")},
                 "part_layers": {n: {"layers": ls.n_layers, "total_m": ls.total_m, "final_m": ls.final_m}
                                 for n, ls in case_part_layers(ctx).items()},
                 "grid_offset_cells": cfg.mesh.grid_offset_cells,
                 "ground_gap": {g.part: {"gap_m": g.gap_m, "level": g.level, "cell_m": g.cell_m,
                                         "cells_in_gap": g.cells_in_gap,
                                         "cells_wanted": (None if g.part in bodies else cfg.mesh.ground_gap_cells),
                                         "level_fixed": g.part in bodies}
                                for g in ctx.ground_gaps},
                 "report": ("openfoam/csm_mesh_report.json (written by Allrun after meshing: layer coverage, checkMesh, "
                            "layer_quality: strict where the relaxed pass left inverted cells and Allrun meshed again)")},
        "parts": {p.name: {"role": p.role, "matrix": [[float(x) for x in row] for row in ctx.pose.matrices[p.name]]}
                  for p in ctx.parts},
        "operations": [{"kind": o.kind, "cs": o.cs, "parts": list(o.parts), "axis": list(o.axis), "point": list(o.point),
                        "angle_rad": o.angle_rad, "vector": list(o.vector)} for o in ctx.pose.operations],
        "coordinate_systems": {k: list(v) for k, v in ctx.pose.coordinate_systems.items()},
        "wheels": {w.name: {"role": w.role, "origin_m": list(w.origin_m), "axis": list(w.axis),
                            "omega_rad_s": w.omega_rad_s, "rolling_radius_m": w.rolling_radius_m, "width_m": w.width_m}
                   for w in ctx.pose.wheels},
        "cad": ctx.cad.to_dict() if ctx.cad is not None else None,
        "ride_height_m": {"front": ctx.ride_height_m[0], "rear": ctx.ride_height_m[1]},
        "clearances": {c.part: c.to_dict() for c in ctx.clearances},
        "mesh_levels": {p.name: [p.level if p.level_min is None else p.level_min, p.level] for p in ctx.parts},
        # radiators: what csm results needs for the cooling flow (mu: the solvers' air, rho * nu)
        "radiators": [dict(r.to_dict(), mu_pa_s=cfg.vehicle.aero.air_density_kg_m3 * NU_AIR_M2_S) for r in ctx.radiators],
        "fans": [f.to_dict() for f in ctx.fans],
        "solvers": list(cfg.solvers),
        "openfoam": {"formulation": cfg.openfoam.formulation, "iterations": cfg.openfoam.iterations},
        "files": {str(p.relative_to(root)): sha256_file(p) for p in files},
    }


def _jsonable(o: Any) -> Any:
    if isinstance(o, dict):
        return {str(k): _jsonable(v) for k, v in o.items()}
    if isinstance(o, list | tuple):
        return [_jsonable(v) for v in o]
    if isinstance(o, float) and not math.isfinite(o):
        return None
    if isinstance(o, str | int | float | bool) or o is None:
        return o
    return str(o)


def write_case(ctx: CaseContext, out: Path, *, force: bool = False, previews: bool = True) -> Path:
    """Write the case to *out* atomically; refuse to replace an existing folder unless *force*."""
    out = Path(out)
    with atomic_dir(out, force=force, what="case folder") as tmp:
        cfg = ctx.cfg
        if "openfoam" in cfg.solvers:
            of = cfg.openfoam
            write_openfoam_case(tmp / "openfoam", OpenFOAMInputs(
                csm_version=csm_version, case_name=cfg.name, parts=ctx.parts, zones=ctx.zones, boxes=ctx.boxes,
                sector=ctx.sector, pose=ctx.pose, formulation=of.formulation, straight=cfg.straight,
                speed_m_s=ctx.speed_m_s, cell_m=cfg.mesh.background_cell_m, layers=cfg.mesh.layers,
                iterations=of.iterations, write_interval=min(of.write_interval, of.iterations), n_procs=of.n_procs,
                rho=cfg.vehicle.aero.air_density_kg_m3, a_ref=cfg.reference_area_m2, l_ref=cfg.reference_length_m,
                turbulence_intensity=of.turbulence_intensity, turbulent_viscosity_ratio=of.turbulent_viscosity_ratio,
                wheel_width_m=WHEEL_WIDTH_DEFAULT_M,  # per wheel: pose.wheels[].width_m (measured from the CAD)
                layer=case_layers(ctx), part_layers={n: ls.n_layers for n, ls in case_part_layers(ctx).items()},
                layer_final_fraction=cfg.mesh.layer_final_thickness, ground_gaps=ctx.ground_gaps,
                design_parts=({n: m for n, (_, m) in ctx.design_parts.items()} if of.geometry == "transform" else None),
                radiators=tuple(foam_radiator(r.name, r.axes, r.coefficients) for r in ctx.radiators),
                fans=tuple(foam_fan(f.name, f.axes, f.curve, cfg.vehicle.aero.air_density_kg_m3,
                                    cfg.vehicle.aero.air_density_kg_m3 * NU_AIR_M2_S) for f in ctx.fans if f.curve)))
        if "starccm" in cfg.solvers:
            from .starccm import write_starccm_macro

            write_starccm_macro(ctx, tmp / "starccm")
        if previews:
            from .preview import write_previews

            write_previews(ctx, tmp)
        (tmp / "summary.txt").write_text(summary_text(ctx), encoding="utf-8")
        (tmp / "manifest.json").write_text(json.dumps(manifest(ctx, tmp), indent=2, sort_keys=True) + "\n", encoding="utf-8")
    return out
