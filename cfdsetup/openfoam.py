"""Write the OpenFOAM case (v1912 as Debian ships it; later ESI versions read it too)."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import trimesh

from .config import ZONE_ROLES
from .context import PartMesh
from .domain import GroundGap, Sector, WakeZone, block_mesh_layout, location_in_mesh
from .numerics import NU_AIR_M2_S, LayerSizing, inlet_turbulence
from .porous import fv_options_text
from .pose import Pose
from .render import num, render
from .stl import stl_ascii

__all__ = ["NU_AIR_M2_S", "OpenFOAMInputs", "pose_steps", "write_openfoam_case"]


@dataclass(frozen=True, slots=True, kw_only=True)
class OpenFOAMInputs:
    """Everything :func:`write_openfoam_case` renders (SI; built by :func:`cfdsetup.case.write_case`)."""

    csm_version: str
    case_name: str
    parts: list[PartMesh]  #: posed, lab frame
    zones: list[WakeZone]
    boxes: list[dict[str, Any]]  #: refinement boxes {name, min, max, level}
    sector: Sector
    pose: Pose
    formulation: str  #: srf | mrf (ignored for a straight case)
    straight: bool
    speed_m_s: float
    cell_m: float  #: background cell size [m]
    layers: int
    iterations: int
    write_interval: int
    n_procs: int
    rho: float  #: air density [kg/m^3]
    a_ref: float  #: reference area [m^2]
    l_ref: float  #: reference length [m]
    turbulence_intensity: float  #: inlet intensity [-]
    turbulent_viscosity_ratio: float  #: inlet nu_t/nu [-]
    wheel_width_m: float
    layer: LayerSizing  #: prism layers (least count, thicknesses) for the wall-function y+ target
    #: layers per wall part (cfdsetup.numerics.case_part_layers); a part not named gets none
    part_layers: dict[str, int] = field(default_factory=dict)
    layer_final_fraction: float = 0.3  #: outermost layer / surface cell the counts were sized for
    ground_gaps: tuple[GroundGap, ...] = ()  #: ground-gap refinement boxes (stated in the mesh report)
    min_layer_coverage_pct: float = 80.0  #: below this the mesh report warns loudly
    design_parts: dict[str, trimesh.Trimesh] | None = None  #: design-frame parts, posed by Allrun (geometry: transform)
    #: radiator cores and fan discs: fvOptions contexts (cfdsetup.porous.foam_radiator / foam_fan), lab frame
    radiators: tuple[dict[str, Any], ...] = ()
    fans: tuple[dict[str, Any], ...] = ()


def pose_steps(pose: Pose) -> list[dict[str, Any]]:
    """The pose operations as surfaceTransformPoints arguments (angles in degrees, full precision)."""
    steps = []
    for op in pose.operations:
        if op.kind == "rotate":
            args = (f"-origin '({op.point[0]!r} {op.point[1]!r} {op.point[2]!r})' -rotate-angle "
                    f"'(({op.axis[0]!r} {op.axis[1]!r} {op.axis[2]!r}) {math.degrees(op.angle_rad)!r})'")
        else:
            args = f"-translate '({op.vector[0]!r} {op.vector[1]!r} {op.vector[2]!r})'"
        steps.append({"cs": op.cs, "parts": list(op.parts), "args": args})
    return steps


def _patch(name: str, **entries: str) -> dict[str, Any]:
    return {"name": name, "entries": list(entries.items())}


def write_openfoam_case(out: Path, inputs: OpenFOAMInputs) -> list[Path]:
    """Render every file of the case described by *inputs* under *out*; returns the written paths."""
    i = inputs
    (csm_version, case_name, parts, zones, boxes, sector, pose, formulation, straight, speed_m_s, cell_m, layers,
     iterations, write_interval, n_procs, rho, a_ref, l_ref, turbulence_intensity, wheel_width_m,
     design_parts) = (i.csm_version, i.case_name, i.parts, i.zones, i.boxes, i.sector, i.pose, i.formulation, i.straight,
                      i.speed_m_s, i.cell_m, i.layers, i.iterations, i.write_interval, i.n_procs, i.rho, i.a_ref,
                      i.l_ref, i.turbulence_intensity, i.wheel_width_m, i.design_parts)
    # radiators and fans are cell zones (snappyHexMesh keeps their cells), not walls: no patch, no wall force
    walls = [p for p in parts if p.role not in ZONE_ROLES]
    written: list[Path] = []

    def put(rel: str, text: str, mode: int | None = None) -> None:
        p = out / rel
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(text, encoding="utf-8", newline="\n")
        if mode is not None:
            p.chmod(mode)
        written.append(p)

    mrf = (not straight) and formulation == "mrf"
    srf = (not straight) and formulation == "srf"
    app = "SRFSimpleFoam" if srf else "simpleFoam"
    vel = "Urel" if srf else "U"
    om = pose.omega_z_rad_s
    base = {"csm_version": csm_version}
    layout = block_mesh_layout(sector, cell_m)
    ptypes = {"inlet": "patch", "outlet": "patch", "ground": "wall", "top": "patch", "side_inner": "patch",
              "side_outer": "patch"}
    desc = (f"straight tunnel, {sector.length_up_m + sector.length_down_m:.2f} m long" if straight else
            f"annular sector {sector.span_deg:.2f} deg, R = {sector.radius_m:g} m, r = [{sector.r_in_m:g}, {sector.r_out_m:g}] m")
    put("system/blockMeshDict", render("openfoam", "blockMeshDict.j2", **base, description=desc, patch_types=ptypes, **layout))
    ncell_est = 2_000_000
    if parts:
        put("system/surfaceFeatureExtractDict", render("openfoam", "surfaceFeatureExtractDict.j2", **base, parts=parts))
        snappy = dict(base, parts=parts, zones=zones, boxes=boxes, layers=layers, location=location_in_mesh(sector),
                      part_layers=i.part_layers, cell_m=cell_m,
                      bare_walls=[p.name for p in walls if not i.part_layers.get(p.name)],
                      layer={"first_m": i.layer.first_m, "expansion": i.layer.expansion,
                             "yplus_target": i.layer.yplus_target, "speed_m_s": speed_m_s,
                             "final_fraction": i.layer_final_fraction},
                      max_local_cells=ncell_est, max_global_cells=20 * ncell_est)
        put("system/snappyHexMeshDict", render("openfoam", "snappyHexMeshDict.j2", **snappy, strict=False))
        if any(i.part_layers.values()):  # Allrun's retry when the relaxed layer stage leaves inverted cells
            put("system/snappyHexMeshDict.strict", render("openfoam", "snappyHexMeshDict.j2", **snappy, strict=True))
    car = [p.name for p in walls] or ["ground"]  # an empty domain reports the force on the ground
    drag_dir = tuple(-x for x in pose.path_tangent)
    pitch_axis = pose.to_centre
    put("system/controlDict", render("openfoam", "controlDict.j2", **base, application=app, iterations=iterations,
                                     write_interval=write_interval, car_patches=car, rho=rho, velocity_field=vel,
                                     cofr=pose.reference_point_m, drag_dir=drag_dir, pitch_axis=pitch_axis,
                                     u_ref=speed_m_s, l_ref=l_ref, a_ref=a_ref, radiators=list(i.radiators)))
    if i.radiators or i.fans:
        put("system/fvOptions", fv_options_text(csm_version=csm_version, velocity_field=vel, radiators=i.radiators,
                                                fans=i.fans))
    put("system/fvSchemes", render("openfoam", "fvSchemes.j2", **base, velocity_field=vel,
                                   # linearUpwind: exact for the linear (solid-body) still-air field; upwind is not
                                   u_scheme="linearUpwind limited"))
    put("system/fvSolution", render("openfoam", "fvSolution.j2", **base, velocity_field=vel))
    put("system/decomposeParDict", render("openfoam", "decomposeParDict.j2", **base, n_procs=max(1, n_procs)))
    put("constant/transportProperties", render("openfoam", "transportProperties.j2", **base, nu=NU_AIR_M2_S))
    put("constant/turbulenceProperties", render("openfoam", "turbulenceProperties.j2", **base))
    if srf:
        put("constant/SRFProperties", render("openfoam", "SRFProperties.j2", **base, omega=om, rpm=om * 60.0 / (2 * math.pi)))
    if mrf:
        nonrot = ["inlet", "outlet", "ground", "top", "side_inner", "side_outer"]
        nonrot += [p.name for p in parts if p.role.startswith("wheel")]
        put("constant/MRFProperties", render("openfoam", "MRFProperties.j2", **base, omega=om, non_rotating=nonrot))
        put("system/topoSetDict", render("openfoam", "topoSetDict.j2", **base))
    if design_parts is None:
        for p in parts:
            put(f"constant/triSurface/{p.name}.stl", stl_ascii([(p.name, p.mesh)]))
    else:
        # design-frame parts, posed by Allrun with surfaceTransformPoints (one call per pose operation)
        for p in parts:
            put(f"constant/triSurface/design/{p.name}.stl", stl_ascii([(p.name, design_parts[p.name])]))
        put("system/csm_pose.sh", render("openfoam", "csm_pose.sh.j2", **base, parts=[p.name for p in parts],
                                         steps=pose_steps(pose)), mode=0o755)
    for z in zones:
        put(f"constant/triSurface/{z.name}.stl", stl_ascii([(z.name, z.mesh)]))
    # --- fields ---------------------------------------------------------------------------
    wheels = {w.name: w for w in pose.wheels}
    u_air = [-speed_m_s * x for x in pose.path_tangent] if straight else [0.0, 0.0, 0.0]
    z3 = "uniform (0 0 0)"
    u_pat: list[dict[str, Any]] = []
    init_patches: dict[str, str] = {}
    if srf:
        u_pat.append(_patch("inlet", type="SRFVelocity", inletValue=z3, relative="no", value=z3))
        u_pat.append(_patch("outlet", type="SRFFreestreamVelocity", UInf="(0 0 0)", relative="no", value=z3))
        u_pat.append(_patch("ground", type="SRFWallVelocity", value=z3))
        init_patches.update(inlet="frame", outlet="frame", ground="ground")
    elif mrf:
        u_pat.append(_patch("inlet", type="fixedValue", value=z3))
        u_pat.append(_patch("outlet", type="inletOutlet", inletValue=z3, value=z3))
        u_pat.append(_patch("ground", type="noSlip"))
    else:
        ua = f"uniform ({num(u_air[0])} {num(u_air[1])} {num(u_air[2])})"
        u_pat.append(_patch("inlet", type="fixedValue", value=ua))
        u_pat.append(_patch("outlet", type="inletOutlet", inletValue=z3, value=ua))
        u_pat.append(_patch("ground", type="fixedValue", value=ua))  # moving ground: at rest in the lab
    for s in ("top", "side_inner", "side_outer"):
        u_pat.append(_patch(s, type="slip"))
    for p in walls:
        if p.role.startswith("wheel"):
            w = wheels[p.name]
            if mrf:
                u_pat.append(_patch(p.name, type="fixedValue", value=z3))
                init_patches[p.name] = p.name
            else:
                u_pat.append(_patch(p.name, type="rotatingWallVelocity",
                                    origin=f"({num(w.origin_m[0])} {num(w.origin_m[1])} {num(w.origin_m[2])})",
                                    axis=f"({num(w.axis[0])} {num(w.axis[1])} {num(w.axis[2])})",
                                    omega=num(w.omega_rad_s), value=z3))
                if srf:
                    init_patches[p.name] = p.name
        else:
            u_pat.append(_patch(p.name, type="noSlip"))
    u_int = (f"uniform ({num(u_air[0])} {num(u_air[1])} {num(u_air[2])})" if straight else z3)
    put(f"0.orig/{vel}", render("openfoam", "field.j2", **base, field_class="volVectorField", field_name=vel,
                                dimensions="[0 1 -1 0 0 0 0]", internal=u_int, patches=u_pat))
    # turbulence at the inlet from intensity and eddy-viscosity ratio (k-omega SST)
    k_in, om_in = inlet_turbulence(speed_m_s, turbulence_intensity, i.turbulent_viscosity_ratio, NU_AIR_M2_S)
    domain_patches = ["inlet", "outlet", "ground", "top", "side_inner", "side_outer"]

    def scalar(name: str, dims: str, inlet_val: float, wall: dict[str, str]) -> None:
        pats = [_patch("inlet", type="fixedValue", value=f"uniform {num(inlet_val)}"),
                _patch("outlet", type="inletOutlet", inletValue=f"uniform {num(inlet_val)}", value=f"uniform {num(inlet_val)}"),
                _patch("ground", **wall)]
        pats += [_patch(s, type="slip") for s in ("top", "side_inner", "side_outer")]
        pats += [_patch(p.name, **wall) for p in walls]
        put(f"0.orig/{name}", render("openfoam", "field.j2", **base, field_class="volScalarField", field_name=name,
                                     dimensions=dims, internal=f"uniform {num(inlet_val)}", patches=pats))

    scalar("k", "[0 2 -2 0 0 0 0]", k_in, {"type": "kqRWallFunction", "value": f"uniform {num(k_in)}"})
    scalar("omega", "[0 0 -1 0 0 0 0]", om_in, {"type": "omegaWallFunction", "value": f"uniform {num(om_in)}"})
    # wall functions: Spalding's law (continuous through the buffer layer, so cells below y+ 30 are not wrong)
    nut_p = [_patch("inlet", type="calculated", value="uniform 0"), _patch("outlet", type="calculated", value="uniform 0"),
             _patch("ground", type="nutUSpaldingWallFunction", value="uniform 0")]
    nut_p += [_patch(s, type="calculated", value="uniform 0") for s in ("top", "side_inner", "side_outer")]
    nut_p += [_patch(p.name, type="nutUSpaldingWallFunction", value="uniform 0") for p in walls]
    put("0.orig/nut", render("openfoam", "field.j2", **base, field_class="volScalarField", field_name="nut",
                             dimensions="[0 2 -1 0 0 0 0]", internal="uniform 0", patches=nut_p))
    p_p = [_patch("inlet", type="zeroGradient"), _patch("outlet", type="fixedValue", value="uniform 0"),
           _patch("ground", type="zeroGradient")]
    p_p += [_patch(s, type="slip") for s in ("top", "side_inner", "side_outer")]
    p_p += [_patch(p.name, type="zeroGradient") for p in walls]
    put("0.orig/p", render("openfoam", "field.j2", **base, field_class="volScalarField", field_name="p",
                           dimensions="[0 2 -2 0 0 0 0]", internal="uniform 0", patches=p_p))
    _ = domain_patches
    params = {
        "mode": "srf" if srf else ("mrf" if mrf else "straight"), "field": vel, "omega_z": om, "air_velocity": u_air,
        "patches": init_patches,
        "wheels": {w.name: {"origin": list(w.origin_m), "axis": list(w.axis), "omega": w.omega_rad_s,
                            "width": w.width_m or wheel_width_m} for w in pose.wheels},
    }
    put("system/csm_init_fields.py", render("openfoam", "csm_init_fields.py.j2", **base,
                                            params_json=json.dumps(params, sort_keys=True)), mode=0o755)
    report = {"layers": layers if parts else 0, "part_layers": dict(i.part_layers) if parts else {},
              "min_coverage_pct": i.min_layer_coverage_pct,
              "layer_first_m": i.layer.first_m, "layer_total_m": i.layer.total_m, "yplus_target": i.layer.yplus_target,
              "ground_gap": {g.part: {"gap_m": g.gap_m, "level": g.level, "cell_m": g.cell_m, "cells_in_gap": g.cells_in_gap}
                             for g in i.ground_gaps}}
    put("system/csm_mesh_report.py", render("openfoam", "csm_mesh_report.py.j2", **base,
                                            min_coverage_pct=i.min_layer_coverage_pct,
                                            params_json=json.dumps(report, sort_keys=True)), mode=0o755)
    put("Allrun", render("openfoam", "Allrun.j2", **base, n_procs=max(1, n_procs), application=app, mrf=mrf,
                                     has_parts=bool(parts), pose_script=design_parts is not None), mode=0o755)
    put("Allclean", render("openfoam", "Allclean.j2", **base), mode=0o755)
    put(f"{case_name}.foam", "")
    return written
