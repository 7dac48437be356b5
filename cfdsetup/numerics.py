"""Near-wall mesh sizing and inlet turbulence, shared by the OpenFOAM and STAR-CCM+ writers.

One y+ strategy for every mesh preset: high-Re wall functions (OpenFOAM ``nutUSpaldingWallFunction``,
STAR-CCM+ "High y+" wall treatment), with the first prism layer sized so that its cell centre sits
at a target y+ (40, inside the 30-100 band) for the friction velocity of a flat plate of the car's
length at the case speed. The yPlus function object (OpenFOAM) measures what the mesh achieved.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

from vehdyn.errors import ConfigError

from .config import ZONE_ROLES

if TYPE_CHECKING:  # pragma: no cover - typing only
    from .context import CaseContext

NU_AIR_M2_S = 1.5e-5  #: kinematic viscosity of air at ~20 °C [m^2/s]

#: target y+ of the first cell centre (wall functions, inside the 30-100 band)
YPLUS_TARGET = 40.0
#: the band csm checks the measured y+ against (wall functions: log layer)
YPLUS_BAND = (30.0, 100.0)
C_MU = 0.09


def flat_plate_cf(reynolds: float) -> float:
    """Turbulent flat-plate skin-friction coefficient, Schlichting's fit c_f = (2 log10 Re - 0.65)^-2.3 [-].

    Valid for 5e5 < Re < 1e9 (Schlichting, Boundary-Layer Theory, 7th ed., eq. 21.16); it is the
    correlation y+ calculators use to size a first cell before the flow is known.
    """
    if not reynolds > 1e4:
        raise ConfigError(f"Reynolds number {reynolds!r}: must be > 1e4 for a turbulent flat-plate estimate")
    return float((2.0 * math.log10(reynolds) - 0.65) ** -2.3)


@dataclass(frozen=True, slots=True)
class LayerSizing:
    """Prism layers for a y+ target: thicknesses in metres, as both solvers are given them."""

    n_layers: int
    expansion: float  #: thickness ratio of consecutive layers [-]
    first_m: float  #: wall-adjacent layer
    total_m: float  #: all layers together
    final_m: float  #: outermost layer
    yplus_target: float
    friction_velocity_m_s: float  #: flat-plate estimate the sizing used


def layer_sizing(speed_m_s: float, length_m: float, nu_m2_s: float, n_layers: int, expansion: float = 1.2,
                 yplus_target: float = YPLUS_TARGET) -> LayerSizing:
    """Layer thicknesses that put the first cell centre at *yplus_target*.

    Parameters
    ----------
    speed_m_s : float
        Reference speed [m/s] (the car's speed).
    length_m : float
        Reference length for the Reynolds number [m] (the car's length).
    nu_m2_s : float
        Kinematic viscosity [m^2/s].
    n_layers : int
        Number of layers [-] (0: none; thicknesses are then 0).
    expansion : float
        Ratio of consecutive layer thicknesses [-].
    yplus_target : float
        y+ of the first cell centre [-].

    Notes
    -----
    u_tau = V sqrt(c_f/2) with :func:`flat_plate_cf` at Re = V L / nu; the first cell centre sits at
    y = y+ nu / u_tau, so the first layer is 2 y thick; layer i is first * expansion**i.
    """
    if n_layers < 0 or expansion < 1.0 or speed_m_s <= 0.0 or length_m <= 0.0 or nu_m2_s <= 0.0:
        raise ConfigError(f"layer sizing: n_layers = {n_layers}, expansion = {expansion}, speed = {speed_m_s} m/s, "
                          f"length = {length_m} m, nu = {nu_m2_s} m^2/s: need n >= 0, expansion >= 1, the rest > 0")
    cf = flat_plate_cf(speed_m_s * length_m / nu_m2_s)
    u_tau = speed_m_s * math.sqrt(0.5 * cf)
    first = 2.0 * yplus_target * nu_m2_s / u_tau if n_layers else 0.0
    total = sum(first * expansion**i for i in range(n_layers))
    final = first * expansion ** (n_layers - 1) if n_layers else 0.0
    return LayerSizing(n_layers, expansion, first, total, final, yplus_target, u_tau)


def inlet_turbulence(speed_m_s: float, intensity: float, viscosity_ratio: float, nu_m2_s: float) -> tuple[float, float]:
    """Inlet k [m^2/s^2] and omega [1/s] from intensity and eddy-viscosity ratio.

    k = 3/2 (I V)^2 and nu_t = (nu_t/nu) nu, omega = k / nu_t (the k-omega SST definition
    nu_t = k/omega in the free stream).
    """
    if not (speed_m_s > 0.0 and intensity > 0.0 and viscosity_ratio > 0.0 and nu_m2_s > 0.0):
        raise ConfigError(f"inlet turbulence: speed {speed_m_s} m/s, intensity {intensity}, viscosity ratio "
                          f"{viscosity_ratio}, nu {nu_m2_s}: all must be > 0")
    k = 1.5 * (intensity * speed_m_s) ** 2
    return k, k / (viscosity_ratio * nu_m2_s)


#: most prism layers csm asks for on one part (snappyHexMesh's collapse rate rises with the count)
MAX_LAYERS = 12


def layer_count(first_m: float, expansion: float, cell_m: float, final_fraction: float, n_min: int,
                n_max: int = MAX_LAYERS) -> int:
    """Layers needed so that the outermost one is *final_fraction* of the local surface cell.

    The first layer is fixed by the y+ target; a stack with too few layers ends in a thin layer next to
    a large cell, which snappyHexMesh's quality checks (minFaceWeight, medial-axis ratio) then remove:
    on the demo car's coarse skidpad 2 layers everywhere covered 43 % of the wall faces, a stack whose
    last layer is ~0.3 of the cell covered 82 % (2026-12-15, docs/cfdsetup.md "Numerics"). So
    n = 1 + round(ln(f h / t1) / ln r), clamped to [n_min, n_max] (f: *final_fraction*, h: *cell_m*,
    t1: *first_m*, r: *expansion*).
    """
    if n_min < 0 or n_max < max(n_min, 1) or not (first_m > 0.0 and cell_m > 0.0 and final_fraction > 0.0):
        raise ConfigError(f"layer count: first {first_m} m, cell {cell_m} m, final fraction {final_fraction}, "
                          f"n in [{n_min}, {n_max}]: sizes and fraction must be > 0, 0 <= n_min <= n_max")
    if n_min == 0:
        return 0
    if expansion <= 1.0:
        return n_min
    n = 1 + round(math.log(max(final_fraction * cell_m / first_m, 1.0)) / math.log(expansion))
    return int(min(max(n, n_min), n_max))


def case_part_layers(ctx: CaseContext) -> dict[str, LayerSizing]:
    """Per wall part: the prism stack both solvers get (same first layer, count from the part's cell).

    The first layer is :func:`case_layers`' (y+ target at the case speed); the count is
    :func:`layer_count` for the part's finest surface level (background cell / 2^level) and the
    preset's ``layer_final_thickness``, at least the preset's ``layers``. Radiator and fan zones get none;
    aero parts (wings) get none when ``mesh.aero_layers`` is false, the medium, default and fine presets' value
    (2-D wing sections against a resolved reference: docs/validation.md, "Session 7").
    """
    mesh = ctx.cfg.mesh
    base = case_layers(ctx)
    out: dict[str, LayerSizing] = {}
    for p in ctx.parts:
        if p.role in ZONE_ROLES:
            continue
        n = (layer_count(base.first_m, mesh.layer_expansion, mesh.background_cell_m / 2 ** p.level,
                         mesh.layer_final_thickness, mesh.layers)
             if base.n_layers and (p.role != "aero" or mesh.aero_layers) else 0)
        out[p.name] = layer_sizing(ctx.speed_m_s, max(ctx.car_length_m, 1.0), NU_AIR_M2_S, n, mesh.layer_expansion)
    return out


def case_layers(ctx: CaseContext) -> LayerSizing:
    """The prism layers of a prepared case: the preset's count and expansion, sized for :data:`YPLUS_TARGET`
    at the case speed with the car's length as the Reynolds length (both solvers get these numbers)."""
    mesh = ctx.cfg.mesh
    return layer_sizing(ctx.speed_m_s, max(ctx.car_length_m, 1.0), NU_AIR_M2_S, mesh.layers, mesh.layer_expansion)
