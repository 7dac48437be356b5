"""The case YAML: strict schema, validated once; everything downstream receives validated values."""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from vehdyn.config import as_float, check_keys, get_bool, get_choice, get_float, load_yaml, resolve_path
from vehdyn.errors import ConfigError
from vehdyn.operating_point import CASE_TOP_KEYS, OperatingPoint
from vehdyn.vehicle import Vehicle, load_vehicle

NAME_RE = re.compile(r"[A-Za-z][A-Za-z0-9_]{0,63}")  #: matched in full (fullmatch: no trailing newline)
#: patch / geometry names csm uses itself: a part may not take one
RESERVED_NAMES = frozenset({"inlet", "outlet", "ground", "top", "side_inner", "side_outer", "domain", "car",
                            "wake_inner", "wake_middle", "wake_outer", "all", "allCells", "design"})
ROLES = ("body", "aero", "wheel_FL", "wheel_FR", "wheel_RL", "wheel_RR", "radiator", "fan")
#: parts that are not walls but porous/momentum-source cell zones (posed with the body, like body and aero)
ZONE_ROLES = ("radiator", "fan")
#: every part that moves with the sprung mass (ride height, roll): walls and zones
SPRUNG_ROLES = ("body", "aero", *ZONE_ROLES)
WHEEL_ROLES = ("wheel_FL", "wheel_FR", "wheel_RL", "wheel_RR")
UNITS_M = {"m": 1.0, "mm": 1e-3, "cm": 1e-2, "in": 0.0254}
TOP_KEYS = CASE_TOP_KEYS


def check_name(value: Any, where: str) -> str:
    """Names reach solver files and Java source: letters, digits, underscore; start with a letter."""
    if not isinstance(value, str) or not NAME_RE.fullmatch(value):
        raise ConfigError(f"{where} = {value!r}: must match [A-Za-z][A-Za-z0-9_]* (max 64 chars; it becomes a "
                          "patch name and a Java identifier)")
    return value


@dataclass(frozen=True, slots=True, kw_only=True)
class PartSpec:
    name: str
    path: Path | None  #: None: generated (demo car)
    unit: str
    role: str
    porous: PorousSpec | None = None  #: role radiator: the core's resistance
    fan: FanSpec | None = None  #: role fan: the fan curve and speed

    @property
    def sprung(self) -> bool:
        """A sprung wall (body or aero): what the car's ride height and envelope are made of."""
        return self.role in ("body", "aero")


@dataclass(frozen=True, slots=True, kw_only=True)
class GeometrySpec:
    demo: bool
    empty: bool = False  #: no car at all: a check that still air stays still
    parts: tuple[PartSpec, ...]
    origin_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    forward: Literal["+x", "-x", "+y", "-y"] = "+x"
    demo_radiators: PorousSpec | None = None  #: the demo car with a radiator core in each sidepod duct
    frame_auto: bool = False  #: frame: auto: origin and forward axis from the four wheel parts
    repair: bool = False  #: repair open / inconsistently oriented parts instead of refusing them
    #: parts whose lowest point in the axle planes is the design ride height (empty: every body/aero part)
    ride_height_parts: tuple[str, ...] = ()
    #: which of design_ride_height_front_m / _rear_m the YAML declares (the others are measured from the CAD)
    design_ride_height_declared: tuple[bool, bool] = (True, True)
    #: which of ride_height_front_m / _rear_m the YAML declares (the others equal the design ride heights)
    ride_height_declared: tuple[bool, bool] = (True, True)
    design_ride_height_front_m: float = 0.035
    design_ride_height_rear_m: float = 0.035
    ride_height_front_m: float = 0.035
    ride_height_rear_m: float = 0.035
    roll_centre_height_m: float = 0.05
    wheel_sink_m: float = 0.01


@dataclass(frozen=True, slots=True, kw_only=True)
class DomainSpec:
    upstream_car_lengths: float = 3.0
    downstream_car_lengths: float = 8.0
    half_width_m: float = 5.0
    height_m: float = 4.0
    max_angle_deg: float = 240.0
    min_inner_radius_fraction: float = 0.3


@dataclass(frozen=True, slots=True, kw_only=True)
class MeshSpec:
    preset: Literal["coarse", "medium", "default", "fine"]
    background_cell_m: float
    body_level: int
    aero_level: int
    wheel_level: int
    wake_levels: tuple[int, int, int]
    near_level: int
    layers: int
    feature_level: int
    #: prism layers: expansion ratio, and the outermost layer's thickness as a fraction of the part's
    #: surface cell, which sets each part's layer count (cfdsetup.numerics.layer_count; ``layers`` is then
    #: the least count). The first layer is sized for the y+ target; both solvers get the same stacks.
    layer_expansion: float = 1.25
    layer_final_thickness: float = 0.3
    #: cells wanted across the gap between a low part (front wing, undertray) and the ground
    ground_gap_cells: int = 3
    #: level of the box between the undertray (role body) and the ground (0: none); a fixed level, the
    #: same for a turn and its straight twin (cfdsetup.domain.ground_gap_boxes)
    underbody_gap_level: int = 5
    #: background grid shifted by this fraction of a cell along and across the path (0.5: placement noise)
    grid_offset_cells: float = 0.0
    slot_level_increment: int = 2  #: slot zones (democar.build_demo_slot_zones): the wing's level + this (0: none)
    aero_layers: bool = False  #: prism layers on aero parts (wings; the presets' values); docs/cfdsetup.md "Numerics"
    #: per-part surface refinement (name, min level, max level) from mesh.parts
    part_levels: tuple[tuple[str, int, int], ...] = ()


#: Near wall: high-Re wall functions (nutUSpaldingWallFunction, valid through the buffer layer), the first prism
#: layer sized for a first-cell-centre y+ of 40 at the case speed, as many layers per part as bring the outermost
#: to ~0.3 of its surface cell (``layers``: the least count; docs/cfdsetup.md "Numerics"). Wings (role aero) get
#: no layers from medium up (``aero_layers``): on 90-300 mm elements the y+ 40 stack separates the main element's
#: suction side (2-D sections vs a resolved low-Re reference: docs/validation.md "Session 7"); coarse (CI) keeps
#: them layered for a clean mesh. Low-Re (y+ ~1) is not offered: snappyHexMesh does not extrude it under 10 mm cells.
MESH_PRESETS: dict[str, dict[str, Any]] = {
    # coarse: for tests and CI (tens of thousands of cells); default: design work; fine: validation. Coarse has
    # no slot zones: its 25 mm wing cells +2 levels still give 2 cells in a 12 mm slot (docs/validation.md)
    "coarse": dict(background_cell_m=0.4, body_level=3, aero_level=4, wheel_level=3, wake_levels=(2, 1, 1),
                   near_level=2, layers=2, feature_level=3, ground_gap_cells=2, underbody_gap_level=4,
                   slot_level_increment=0, aero_layers=True),
    # medium: coarse's levels on a background 0.4/1.58 m, so cells run coarse -> medium -> default in steps of
    # ~1.58 (default = 0.32 m, every level +1) for the mesh study (Celik GCI needs three levels); approximately
    # systematic: the count-based front-wing gap box and the outer wake level do not scale (docs/validation.md)
    "medium": dict(background_cell_m=0.253, body_level=3, aero_level=4, wheel_level=3, wake_levels=(2, 1, 1),
                   near_level=2, layers=2, feature_level=3, ground_gap_cells=2, underbody_gap_level=4, aero_layers=False),
    "default": dict(background_cell_m=0.32, body_level=4, aero_level=5, wheel_level=4, wake_levels=(3, 2, 1),
                    near_level=3, layers=3, feature_level=4, ground_gap_cells=3, underbody_gap_level=5, aero_layers=False),
    "fine": dict(background_cell_m=0.25, body_level=5, aero_level=6, wheel_level=5, wake_levels=(4, 3, 2),
                 near_level=4, layers=1, feature_level=5, ground_gap_cells=5, underbody_gap_level=6, aero_layers=False),
}


@dataclass(frozen=True, slots=True, kw_only=True)
class OpenFoamSpec:
    formulation: Literal["srf", "mrf"] = "srf"
    #: posed: csm writes the posed STLs; transform: design-frame STLs posed by the case's own
    #: Allrun (surfaceTransformPoints replays the pose operations), so sweeps can share geometry
    geometry: Literal["posed", "transform"] = "posed"
    iterations: int = 500
    write_interval: int = 100  #: < iterations: intermediate fields (the last two are kept)
    n_procs: int = 1
    #: inlet turbulence: intensity I (k = 3/2 (I V)^2) and eddy-viscosity ratio nu_t/nu (omega = k/nu_t);
    #: 1-10 is usual for external aero (still air on a track)
    turbulence_intensity: float = 0.01
    turbulent_viscosity_ratio: float = 10.0


@dataclass(frozen=True, slots=True, kw_only=True)
class CaseConfig:
    """A validated case YAML."""

    name: str
    source: Path | None
    raw: Mapping[str, Any]
    vehicle: Vehicle
    operating_point: OperatingPoint
    straight: bool
    straight_pose: Literal["level", "turn"]  #: a straight case's: level, or its turn's roll, steer, sideslip
    geometry: GeometrySpec
    domain: DomainSpec
    mesh: MeshSpec
    solvers: tuple[str, ...]
    openfoam: OpenFoamSpec
    reference_area_m2: float
    reference_length_m: float
    extra: dict[str, Any] = field(default_factory=dict)

    @classmethod
    def from_yaml(cls, path: str | Path) -> CaseConfig:
        p = Path(path)
        return cls.from_mapping(load_yaml(p), p.parent.resolve(), source=p.resolve())

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any], base_dir: Path, source: Path | None = None) -> CaseConfig:
        check_keys(data, "case", required=("name", "operating_point", "vehicle"), optional=TOP_KEYS)
        name = check_name(data["name"], "name")
        veh = load_vehicle(data["vehicle"], base_dir, "vehicle")
        op = OperatingPoint.from_mapping(data["operating_point"] or {})
        straight = get_bool(data, "straight", "", False)
        pose: Literal["level", "turn"] = get_choice(data, "straight_pose", "", ("level", "turn"), "level")
        geo = _geometry(data.get("geometry") or {}, base_dir)
        dom = _domain(data.get("domain") or {})
        mesh = _mesh(data.get("mesh") or {})
        solvers_raw = data.get("solvers", ["openfoam", "starccm"])
        solvers_raw = [solvers_raw] if isinstance(solvers_raw, str) else solvers_raw
        if not isinstance(solvers_raw, list) or not solvers_raw:
            raise ConfigError("solvers: must be a list from openfoam, starccm")
        for s in solvers_raw:
            if s not in ("openfoam", "starccm"):
                raise ConfigError(f"solvers: {s!r} unknown; allowed: openfoam, starccm")
        of = _openfoam(data.get("openfoam") or {})
        zoned = [p.name for p in geo.parts if p.role in ZONE_ROLES] + (["demo_radiators"] if geo.demo_radiators else [])
        if zoned and of.formulation == "mrf" and not straight:
            raise ConfigError(f"openfoam.formulation = 'mrf' with radiators/fans ({', '.join(zoned)}): OpenFOAM's porosity "
                              "acts on the absolute velocity, not the velocity through the core in an MRF zone; use srf")
        ref = data.get("reference") or {}
        check_keys(ref, "reference", optional=("area_m2", "length_m"))
        a_ref = get_float(ref, "area_m2", "reference", default=veh.aero.reference_area_m2, lo=0.0, lo_open=True)
        l_ref = get_float(ref, "length_m", "reference", default=veh.aero.reference_length_m, lo=0.0, lo_open=True)
        if data.get("starccm") is not None:
            check_keys(data["starccm"], "starccm", optional=())
        return cls(name=name, source=source, raw=dict(data), vehicle=veh, operating_point=op, straight=straight, straight_pose=pose,
                   geometry=geo, domain=dom, mesh=mesh, solvers=tuple(dict.fromkeys(solvers_raw)), openfoam=of,
                   reference_area_m2=a_ref, reference_length_m=l_ref)


def _vec3(value: Any, where: str) -> tuple[float, float, float]:
    if not isinstance(value, list | tuple) or len(value) != 3:
        raise ConfigError(f"{where} = {value!r}: must be [x, y, z] in metres")
    x, y, z = (as_float(v, f"{where}[{i}]") for i, v in enumerate(value))
    return (x, y, z)


def _geometry(g: Mapping[str, Any], base: Path) -> GeometrySpec:
    w = "geometry"
    check_keys(g, w, optional=("demo", "empty", "parts", "frame", "design_ride_height_front_m", "design_ride_height_rear_m",
                               "ride_height_front_m", "ride_height_rear_m", "roll_centre_height_m", "wheel_sink_m",
                               "repair", "ride_height_parts", "demo_radiators"))
    parts_raw = g.get("parts")
    empty = get_bool(g, "empty", w, False)
    if empty and parts_raw is not None:
        raise ConfigError("geometry: empty: true (a sector without a car, for checks) takes no parts")
    demo = get_bool(g, "demo", w, parts_raw is None and not empty)
    if demo and parts_raw is not None:
        raise ConfigError("geometry: give either demo: true or a list of parts, not both")
    parts: list[PartSpec] = []
    if not demo and not empty:
        if not isinstance(parts_raw, list) or not parts_raw:
            raise ConfigError("geometry.parts: must be a non-empty list of {name, file, unit, role}")
        for i, pr in enumerate(parts_raw):
            pw = f"geometry.parts[{i}]"
            role = get_choice(pr, "role", pw, ROLES) if isinstance(pr, Mapping) else ""
            extra = {"radiator": ("porous",), "fan": ("fan",)}.get(role, ())
            check_keys(pr, pw, required=("name", "file", "unit", "role", *extra))
            unit = get_choice(pr, "unit", pw, tuple(UNITS_M))
            path = resolve_path(pr["file"], f"{pw}.file", base)
            if path.suffix.lower() not in (".stl", ".obj"):
                raise ConfigError(f"{pw}.file = {pr['file']!r}: must be an .stl or .obj file")
            pname = check_name(pr["name"], f"{pw}.name")
            if pname in RESERVED_NAMES or pname.startswith(("box_", "slot_")):
                raise ConfigError(f"{pw}.name = {pname!r}: reserved for csm's own patches/zones "
                                  f"({', '.join(sorted(RESERVED_NAMES))}, box_*, slot_*)")
            parts.append(PartSpec(name=pname, path=path, unit=unit, role=role,
                                  porous=porous_spec(pr["porous"], f"{pw}.porous") if role == "radiator" else None,
                                  fan=fan_spec(pr["fan"], f"{pw}.fan") if role == "fan" else None))
        names = [p.name for p in parts]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise ConfigError(f"geometry.parts: duplicate part name(s) {', '.join(dup)}")
        roles = [p.role for p in parts]
        for r in WHEEL_ROLES:
            if roles.count(r) != 1:
                raise ConfigError(f"geometry.parts: exactly one part with role {r} is required, found {roles.count(r)}")
        if not any(p.sprung for p in parts):
            raise ConfigError("geometry.parts: at least one part with role body or aero is required")
    frame = g.get("frame") or {}
    auto = frame == "auto"
    if auto and (demo or empty):
        raise ConfigError("geometry.frame = 'auto': only for a car given as parts (the demo car has its own frame)")
    if auto:
        frame = {}
    elif isinstance(frame, str):
        raise ConfigError(f"geometry.frame = {frame!r}: must be 'auto' or a mapping {{origin_m: [x, y, z], forward: +x}}")
    check_keys(frame, "geometry.frame", optional=("origin_m", "forward"))
    origin = _vec3(frame["origin_m"], "geometry.frame.origin_m") if "origin_m" in frame else (0.0, 0.0, 0.0)
    fwd: Literal["+x", "-x", "+y", "-y"] = get_choice(frame, "forward", "geometry.frame", ("+x", "-x", "+y", "-y"), "+x")
    repair = get_bool(g, "repair", w, False)
    rparts_raw = g.get("ride_height_parts", [])
    if not isinstance(rparts_raw, list) or not all(isinstance(x, str) for x in rparts_raw):
        raise ConfigError(f"geometry.ride_height_parts = {rparts_raw!r}: must be a list of part names")
    sprung_names = {p.name for p in parts if p.sprung}
    for x in rparts_raw:
        if demo or empty or x not in sprung_names:
            raise ConfigError(f"geometry.ride_height_parts: {x!r} is not a body/aero part; allowed: "
                              f"{', '.join(sorted(sprung_names)) or '(none: only for a car given as parts)'}")

    def rh(k: str, d: float) -> float:
        return get_float(g, k, w, default=d, lo=0.0, hi=0.3, unit="m")

    dfr = rh("design_ride_height_front_m", 0.035)
    drr = rh("design_ride_height_rear_m", 0.035)
    # a car given as parts: an undeclared design ride height is measured from the CAD (the demo car's are inputs)
    own = not demo and not empty
    declared = (not own or "design_ride_height_front_m" in g, not own or "design_ride_height_rear_m" in g)
    demo_rad = None
    if g.get("demo_radiators") is not None:
        if not demo:
            raise ConfigError("geometry.demo_radiators: only for the demo car (a car given as parts has role: radiator parts)")
        check_keys(g["demo_radiators"], "geometry.demo_radiators", required=("porous",))
        demo_rad = porous_spec(g["demo_radiators"]["porous"], "geometry.demo_radiators.porous")
    return GeometrySpec(demo=demo, empty=empty, parts=tuple(parts), origin_m=origin, forward=fwd, demo_radiators=demo_rad,
                        frame_auto=auto, repair=repair, ride_height_parts=tuple(rparts_raw),
                        design_ride_height_declared=declared,
                        ride_height_declared=("ride_height_front_m" in g, "ride_height_rear_m" in g),
                        design_ride_height_front_m=dfr, design_ride_height_rear_m=drr,
                        ride_height_front_m=rh("ride_height_front_m", dfr), ride_height_rear_m=rh("ride_height_rear_m", drr),
                        roll_centre_height_m=get_float(g, "roll_centre_height_m", w, default=0.05, lo=-0.5, hi=1.0, unit="m"),
                        wheel_sink_m=get_float(g, "wheel_sink_m", w, default=0.01, lo=0.0, hi=0.05, unit="m"))


def _domain(d: Mapping[str, Any]) -> DomainSpec:
    w = "domain"
    keys = ("upstream_car_lengths", "downstream_car_lengths", "half_width_m", "height_m", "max_angle_deg",
            "min_inner_radius_fraction")
    check_keys(d, w, optional=keys)
    df = DomainSpec()
    lims = {"upstream_car_lengths": (0.5, 50.0), "downstream_car_lengths": (1.0, 100.0), "half_width_m": (0.5, 100.0),
            "height_m": (0.5, 100.0), "max_angle_deg": (5.0, 330.0), "min_inner_radius_fraction": (0.05, 0.95)}
    return DomainSpec(**{k: get_float(d, k, w, default=getattr(df, k), lo=lims[k][0], hi=lims[k][1]) for k in keys})


def _mesh(m: Mapping[str, Any]) -> MeshSpec:
    w = "mesh"
    over = ("background_cell_m", "body_level", "aero_level", "wheel_level", "wake_levels", "near_level", "layers",
            "feature_level", "layer_expansion", "layer_final_thickness", "ground_gap_cells", "underbody_gap_level",
            "grid_offset_cells", "slot_level_increment")
    check_keys(m, w, optional=("preset", "parts", "aero_layers") + over)
    preset = get_choice(m, "preset", w, tuple(MESH_PRESETS), "default")
    vals = dict(MESH_PRESETS[preset], aero_layers=get_bool(m, "aero_layers", w, MESH_PRESETS[preset]["aero_layers"]))
    for k in over:
        if k not in m:
            continue
        if k == "background_cell_m":
            vals[k] = get_float(m, k, w, lo=0.01, hi=5.0, unit="m")
        elif k == "layer_expansion":
            vals[k] = get_float(m, k, w, lo=1.0, hi=2.0)
        elif k == "layer_final_thickness":
            vals[k] = get_float(m, k, w, lo=0.05, hi=1.0)
        elif k == "grid_offset_cells":
            vals[k] = get_float(m, k, w, lo=0.0, hi=1.0)
        elif k in ("ground_gap_cells", "underbody_gap_level", "slot_level_increment"):
            v = m[k]
            hi, zero = {"ground_gap_cells": (20, "ground-gap box"), "underbody_gap_level": (8, "ground-gap box"),
                        "slot_level_increment": (4, "slot zones")}[k]
            if isinstance(v, bool) or not isinstance(v, int) or not 0 <= v <= hi:
                raise ConfigError(f"mesh.{k} = {v!r}: must be an integer in [0, {hi}] (0: no {zero})")
            vals[k] = v
        elif k == "wake_levels":
            v = m[k]
            if not isinstance(v, list) or len(v) != 3:
                raise ConfigError(f"mesh.wake_levels = {v!r}: must be three refinement levels [inner, middle, outer]")
            vals[k] = tuple(_level(x, "mesh.wake_levels") for x in v)
        else:
            vals[k] = _level(m[k], f"mesh.{k}")
    return MeshSpec(preset=preset, part_levels=_part_levels(m.get("parts")), **vals)  # type: ignore[arg-type]


def _part_levels(v: Any) -> tuple[tuple[str, int, int], ...]:
    """mesh.parts: {name: {level: N | [min, max]}} -> ((name, min, max), ...); names are checked against the car later."""
    if v is None:
        return ()
    if not isinstance(v, Mapping):
        raise ConfigError(f"mesh.parts = {v!r}: must be a mapping {{part_name: {{level: [min, max]}}}}")
    out = []
    for name, spec in v.items():
        where = f"mesh.parts.{name}"
        check_name(name, "mesh.parts key")
        check_keys(spec if spec is not None else {}, where, required=("level",))
        lv = spec["level"]
        if isinstance(lv, list):
            if len(lv) != 2:
                raise ConfigError(f"{where}.level = {lv!r}: must be one level or [min, max]")
            lo, hi = _level(lv[0], f"{where}.level"), _level(lv[1], f"{where}.level")
            if lo > hi:
                raise ConfigError(f"{where}.level = {lv!r}: min level above max level")
        else:
            lo = hi = _level(lv, f"{where}.level")
        out.append((str(name), lo, hi))
    return tuple(sorted(out))


def _level(v: Any, where: str) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or not 0 <= v <= 10:
        raise ConfigError(f"{where} = {v!r}: must be an integer refinement level in [0, 10]")
    return v


def _openfoam(o: Mapping[str, Any]) -> OpenFoamSpec:
    w = "openfoam"
    check_keys(o, w, optional=("formulation", "geometry", "iterations", "write_interval", "n_procs", "turbulence_intensity",
                               "turbulent_viscosity_ratio"))
    it = o.get("iterations", 500)
    if isinstance(it, bool) or not isinstance(it, int) or not 1 <= it <= 100000:
        raise ConfigError(f"openfoam.iterations = {it!r}: must be an integer in [1, 100000]")
    wi = o.get("write_interval", max(1, min(100, it // 2)))
    if isinstance(wi, bool) or not isinstance(wi, int) or not 1 <= wi <= 100000:
        raise ConfigError(f"openfoam.write_interval = {wi!r}: must be an integer in [1, 100000]")
    npr = o.get("n_procs", 1)
    if isinstance(npr, bool) or not isinstance(npr, int) or not 1 <= npr <= 4096:
        raise ConfigError(f"openfoam.n_procs = {npr!r}: must be an integer in [1, 4096]")
    return OpenFoamSpec(
        formulation=get_choice(o, "formulation", w, ("srf", "mrf"), "srf"),
        geometry=get_choice(o, "geometry", w, ("posed", "transform"), "posed"),
        iterations=it, write_interval=wi, n_procs=npr,
        turbulence_intensity=get_float(o, "turbulence_intensity", w, default=0.01, lo=1e-4, hi=0.3),
        turbulent_viscosity_ratio=get_float(o, "turbulent_viscosity_ratio", w, default=10.0, lo=0.1, hi=1e4),
    )


def car_length_m(veh: Vehicle) -> float:
    """Nominal car length for domain sizing [m]: wheelbase plus overhangs (1.9 L, ~2.9 m for FSAE)."""
    return 1.9 * veh.wheelbase_m



# ---------------------------------------------------------------- radiators and fans (role: radiator / fan) ----------

#: air at the curve's test conditions, unless the part says otherwise (ISA sea level, 15 °C)
CURVE_RHO_KG_M3 = 1.225
CURVE_MU_PA_S = 1.79e-5


@dataclass(frozen=True, slots=True, kw_only=True)
class PorousSpec:
    """A radiator core's resistance: given directly or as a Δp(V) curve fitted once the core is measured."""

    darcy_1_m2: float | None = None
    forchheimer_1_m: float | None = None
    curve_velocity_m_s: tuple[float, ...] = ()
    curve_pressure_drop_pa: tuple[float, ...] = ()
    curve_rho_kg_m3: float = CURVE_RHO_KG_M3
    curve_mu_pa_s: float = CURVE_MU_PA_S
    tangential_factor: float = 1000.0
    thickness_m: float | None = None  #: None: measured from the part (thinnest box axis)


@dataclass(frozen=True, slots=True, kw_only=True)
class FanSpec:
    """A fan disc: straight-line curve through the points (or a fixed jump), scaled by the speed fraction."""

    flow_m3_s: tuple[float, ...] = ()
    pressure_rise_pa: tuple[float, ...] = ()
    pressure_jump_pa: float | None = None
    speed_fraction: float = 0.0  #: 0 = off (the default); 1 = rated speed


def _float_list(v: Any, where: str, *, lo: float | None = None) -> tuple[float, ...]:
    if not isinstance(v, list | tuple) or not v:
        raise ConfigError(f"{where} = {v!r}: must be a non-empty list of numbers")
    if len(v) > 1000:
        raise ConfigError(f"{where}: {len(v)} values; at most 1000")
    return tuple(as_float(x, f"{where}[{i}]", lo=lo) for i, x in enumerate(v))


def porous_spec(p: Mapping[str, Any], where: str) -> PorousSpec:
    """``porous:`` of a ``role: radiator`` part (curves are checked here; the fit needs the measured core)."""
    check_keys(p, where, optional=("darcy_1_m2", "forchheimer_1_m", "pressure_drop_curve", "tangential_factor",
                                   "thickness_m"))
    direct = "darcy_1_m2" in p or "forchheimer_1_m" in p
    curve = p.get("pressure_drop_curve")
    if direct == (curve is not None):
        raise ConfigError(f"{where}: give either darcy_1_m2 and forchheimer_1_m, or pressure_drop_curve (not both, not neither)")
    tf = get_float(p, "tangential_factor", where, default=1000.0, lo=1.0, hi=1e6)
    th = get_float(p, "thickness_m", where, lo=1e-3, hi=0.5, unit="m") if "thickness_m" in p else None
    if direct:
        d = get_float(p, "darcy_1_m2", where, default=0.0, lo=0.0, hi=1e14, unit="1/m2")
        f = get_float(p, "forchheimer_1_m", where, default=0.0, lo=0.0, hi=1e8, unit="1/m")
        if d == 0.0 and f == 0.0:
            raise ConfigError(f"{where}: darcy_1_m2 and forchheimer_1_m are both 0; a radiator core needs a resistance")
        return PorousSpec(darcy_1_m2=d, forchheimer_1_m=f, tangential_factor=tf, thickness_m=th)
    cw = f"{where}.pressure_drop_curve"
    assert curve is not None  # direct == False here
    check_keys(curve, cw, required=("velocity_m_s", "pressure_drop_pa"), optional=("air_density_kg_m3", "air_viscosity_pa_s"))
    v = _float_list(curve["velocity_m_s"], f"{cw}.velocity_m_s", lo=0.0)
    dp = _float_list(curve["pressure_drop_pa"], f"{cw}.pressure_drop_pa", lo=0.0)
    if len(v) != len(dp):
        raise ConfigError(f"{cw}: {len(v)} velocities but {len(dp)} pressure drops; one pressure drop per velocity")
    if len(v) < 2:
        raise ConfigError(f"{cw}: {len(v)} point; at least 2 (velocity, pressure drop) points are needed for a fit")
    rho = get_float(curve, "air_density_kg_m3", cw, default=CURVE_RHO_KG_M3, lo=0.5, hi=2.0, unit="kg/m3")
    mu = get_float(curve, "air_viscosity_pa_s", cw, default=CURVE_MU_PA_S, lo=1e-6, hi=1e-4, unit="Pa s")
    return PorousSpec(curve_velocity_m_s=v, curve_pressure_drop_pa=dp, curve_rho_kg_m3=rho, curve_mu_pa_s=mu,
                      tangential_factor=tf, thickness_m=th)


def fan_spec(p: Mapping[str, Any], where: str) -> FanSpec:
    """``fan:`` of a ``role: fan`` part."""
    check_keys(p, where, optional=("curve", "pressure_jump_pa", "speed_fraction"))
    speed = get_float(p, "speed_fraction", where, default=0.0, lo=0.0, hi=1.5)
    if ("curve" in p) == ("pressure_jump_pa" in p):
        raise ConfigError(f"{where}: give either curve (flow_m3_s, pressure_rise_pa) or pressure_jump_pa")
    if "pressure_jump_pa" in p:
        return FanSpec(pressure_jump_pa=get_float(p, "pressure_jump_pa", where, lo=0.0, lo_open=True, hi=1e4, unit="Pa"),
                       speed_fraction=speed)
    cw = f"{where}.curve"
    check_keys(p["curve"], cw, required=("flow_m3_s", "pressure_rise_pa"))
    q = _float_list(p["curve"]["flow_m3_s"], f"{cw}.flow_m3_s", lo=0.0)
    dp = _float_list(p["curve"]["pressure_rise_pa"], f"{cw}.pressure_rise_pa")
    if len(q) != len(dp):
        raise ConfigError(f"{cw}: {len(q)} flows but {len(dp)} pressure rises; one pressure rise per flow")
    if len(q) < 2:
        raise ConfigError(f"{cw}: {len(q)} point; at least 2 (flow, pressure rise) points are needed")
    return FanSpec(flow_m3_s=q, pressure_rise_pa=dp, speed_fraction=speed)
