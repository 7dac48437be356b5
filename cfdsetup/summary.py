"""``summary.txt``: a case folder described for a person (what was posed, measured, changed, and what to run).

Plain text, deterministic (no timestamps), millimetres and degrees at this edge only. The same values
are in ``manifest.json`` in SI.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

from vehdyn.constants import GRAVITY_M_S2

if TYPE_CHECKING:  # pragma: no cover - typing only
    from .cad import Clearance
    from .context import CaseContext
    from .geometry import CadGeometry

#: cells across a surface band counted per part in the rough cell estimate (refinement + buffer layers)
SURFACE_BAND_CELLS = 4.0


def estimated_cells(ctx: CaseContext) -> dict[str, float]:
    """A rough upper estimate of the snappyHexMesh cell count, by source.

    Notes
    -----
    background: domain volume / c^3 (c the background cell); each refinement region (wake zone, box):
    its volume / h^3 with h = c / 2^level; each part: SURFACE_BAND_CELLS * area / h_p^2 at its surface
    level. Overlapping regions are counted twice, so this is an upper estimate (typically 1.2-2x).
    """
    cfg = ctx.cfg
    c = cfg.mesh.background_cell_m
    s = ctx.sector
    if s.straight:
        vol = (s.length_up_m + s.length_down_m) * 2 * s.half_width_m * s.height_m
    else:
        vol = math.radians(s.span_deg) / 2 * (s.r_out_m**2 - s.r_in_m**2) * s.height_m
    out = {"background": vol / c**3}
    reg = 0.0
    for z in ctx.zones:
        reg += abs(float(z.mesh.volume)) / (c / 2**z.level) ** 3
    for b in ctx.boxes:
        v = math.prod(float(hi - lo) for lo, hi in zip(b["min"], b["max"], strict=True))
        reg += v / (c / 2 ** int(b["level"])) ** 3
    out["refinement_regions"] = reg
    out["surfaces"] = sum(SURFACE_BAND_CELLS * float(p.mesh.area) / (c / 2**p.level) ** 2 for p in ctx.parts)
    out["total"] = out["background"] + out["refinement_regions"] + out["surfaces"]
    return out


def _mm(v: Any) -> str:
    return "(" + ", ".join(f"{round(1000 * float(x), 1) + 0.0:.1f}" for x in v) + ") mm"  # + 0.0: no "-0.0"


def summary_text(ctx: CaseContext) -> str:
    """The text of ``summary.txt`` for a prepared case (see module docstring)."""
    cfg = ctx.cfg
    cadg: CadGeometry | None = ctx.cad
    clear: tuple[Clearance, ...] = ctx.clearances
    L: list[str] = []
    add = L.append
    add(f"csm case {cfg.name}")
    add("=" * len(L[0]))
    add("")
    add("Operating point")
    if cfg.straight:
        add(f"  straight line, V = {ctx.speed_m_s:.3f} m/s")
        if ctx.posed_state is not None:
            d = ctx.posed_state.to_dict()
            add(f"  posed as its {cfg.operating_point.direction} turn R = {d['radius_m']:g} m (straight_pose: turn): steer "
                f"inner/outer {d['steer_inner_deg']:.3f}/{d['steer_outer_deg']:.3f} deg, sideslip {d['sideslip_deg']:.4f} deg, "
                f"roll {d['roll_deg']:.4f} deg; no rotating frame")
    else:
        assert ctx.steady is not None
        d = ctx.steady.to_dict()
        add(f"  {cfg.operating_point.direction} turn, R = {ctx.radius_m:g} m, V = {ctx.speed_m_s:.3f} m/s, "
            f"a_y = {ctx.speed_m_s**2 / ctx.radius_m / GRAVITY_M_S2:.3f} G, Omega = {ctx.omega_z_rad_s:+.5f} rad/s")
        add(f"  steer inner/outer {d['steer_inner_deg']:.3f}/{d['steer_outer_deg']:.3f} deg, sideslip "
            f"{d['sideslip_deg']:.4f} deg, roll {d['roll_deg']:.4f} deg")
    g = cfg.geometry
    add("")
    add("Car and pose")
    if cadg is not None:
        fr = cadg.frame_source
        add(f"  geometry: {'demo car' if fr == 'demo' else f'{len(cadg.parts)} CAD parts'}; frame {fr}: forward {cadg.forward}, "
            f"design origin at CAD {_mm(cadg.origin_m)}")
        dh = cadg.design_ride_height_m
        src = cadg.design_ride_height_source
        add(f"  design ride height front/rear {1000 * dh[0]:.1f}/{1000 * dh[1]:.1f} mm ({src[0]}/{src[1]})")
    pose_rh = ctx.ride_height_m
    add(f"  posed ride height front/rear {1000 * pose_rh[0]:.1f}/{1000 * pose_rh[1]:.1f} mm, roll centre "
        f"{1000 * g.roll_centre_height_m:.0f} mm above the ground below the rear axle")
    add("")
    add("Wheels (spin about the CAD wheel centre, rolling without slip on the ground)")
    for w in ctx.pose.wheels:
        meas = cadg.wheels.get(w.role) if cadg is not None else None
        extra = f", radius {1000 * meas.radius_m:.1f} mm, width {1000 * meas.width_m:.0f} mm" if meas is not None else ""
        add(f"  {w.role} ({w.name}): omega {w.omega_rad_s:+.3f} rad/s, centre {_mm(w.origin_m)} (lab), "
            f"rolling radius {1000 * w.rolling_radius_m:.1f} mm{extra}")
    if cadg is not None and any(v > 0 for v in cadg.sink_m.values()):
        add("  contact patch: wheels grown radially by " + ", ".join(f"{n} {1000 * v:.1f} mm" for n, v in cadg.sink_m.items())
            + f" to cut {1000 * g.wheel_sink_m:.0f} mm into the ground (geometry.wheel_sink_m)")
    add("")
    add("Ground clearance after posing (lowest point of each part)")
    for c in clear:
        flag = "  WARNING" if c.warning else ""
        add(f"  {c.part:<16} {1000 * c.clearance_m:8.1f} mm = {c.cells:5.1f} cells at {_mm(c.where_design_m)} (car frame)"
            f"{flag}")
    warn = [c.warning for c in clear if c.warning]
    for text in warn:
        add(f"  ! {text}")
    add("")
    add("Repairs")
    recs = [r for r in (cadg.repairs if cadg is not None else ()) if r.actions]
    if not recs:
        add("  none")
    for r in recs:
        for a in r.actions:
            add(f"  {r.part}: {a}")
    if ctx.radiators or ctx.fans:
        add("")
        add("Radiators and fans (porous cores / fan discs: cell zones, see docs/cooling.md)")
        for rz in ctx.radiators:
            cf = rz.coefficients
            how = (f"fitted to the pressure-drop curve (max residual {100 * rz.fit.max_relative_residual:.1f} %)"
                   if rz.fit is not None else "given")
            nv = rz.axes.normal
            add(f"  {rz.name:<16} core {1000 * rz.axes.thickness_m:.0f} mm thick, face {rz.axes.face_area_m2:.4f} m2, normal "
                f"({nv[0]:+.3f} {nv[1]:+.3f} {nv[2]:+.3f}); d = {cf.darcy_1_m2:.4g} 1/m2, f = {cf.forchheimer_1_m:.4g} 1/m ({how})")
        for fz in ctx.fans:
            fc = fz.curve
            state = ("off" if fc is None else
                     f"speed {fc.speed_fraction:g}: dp = {fc.shutoff_pressure_pa:.1f} s^2 - {fc.slope_pa_s_m3:.1f} s Q Pa")
            add(f"  {fz.name:<16} fan disc {1000 * fz.axes.thickness_m:.0f} mm, {fz.axes.face_area_m2:.4f} m2, {state}")
    add("")
    m = cfg.mesh
    add(f"Mesh (preset {m.preset}, background cell {1000 * m.background_cell_m:.0f} mm, layered walls get >= {m.layers} prism layers)")
    from .numerics import case_part_layers

    stacks = case_part_layers(ctx)
    for p in ctx.parts:
        lo = getattr(p, "level_min", None)
        lv = f"{lo}-{p.level}" if lo is not None and lo != p.level else f"{p.level}"
        n = stacks[p.name].n_layers if p.name in stacks else None
        lay = ("" if n is None else f", {n} prism layers" if n else
               ", no prism layers" + (" (mesh.aero_layers false)" if p.role == "aero" and not m.aero_layers else ""))
        add(f"  {p.name:<16} level {lv:<5} surface cell {1000 * m.background_cell_m / 2**p.level:6.1f} mm{lay}")
    est = estimated_cells(ctx)
    add(f"  estimated cells ~{est['total'] / 1e6:.2f} M (rough upper estimate: background {est['background'] / 1e6:.2f} M, "
        f"refinement regions {est['refinement_regions'] / 1e6:.2f} M, surfaces {est['surfaces'] / 1e6:.2f} M)")
    add("")
    add("Reference values (coefficients: path axes at the CG ground point)")
    add(f"  area {cfg.reference_area_m2:g} m2, length {cfg.reference_length_m:g} m, rho "
        f"{cfg.vehicle.aero.air_density_kg_m3:g} kg/m3, q = 1/2 rho (Omega R)^2 = {ctx.q_pa:.2f} Pa")
    add("")
    add("Next")
    if "openfoam" in cfg.solvers:
        add("  (cd openfoam && ./Allrun [NP])      mesh and solve with OpenFOAM")
    if "starccm" in cfg.solvers:
        add("  starccm/run_star.sh                 or play the macro starccm/*.java in STAR-CCM+")
    add("  csm results <this folder> [--json]  coefficients per part with the convergence verdict")
    add("  look at preview_*.png first: parts, pose, domain and refinement")
    return "\n".join(L) + "\n"
