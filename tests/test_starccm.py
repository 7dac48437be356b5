"""The STAR-CCM+ macro: Java syntax, the paper's coordinate systems, and the pose replayed from the Java text.

No STAR-CCM+ licence is available, so the macro is checked for syntax (javalang) and for the numbers it
carries: the rotate/translate calls are read back from the parsed Java, replayed in numpy on the
design-frame STLs the macro imports, and compared with csm's posed parts (OpenFOAM's STLs).
"""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Any

import javalang
import numpy as np
import pytest
import trimesh
import yaml

from cfdsetup.case import prepare_case
from cfdsetup.config import CaseConfig
from cfdsetup.context import CaseContext
from cfdsetup.render import java_string, render
from cfdsetup.starccm import (
    DOMAIN_PATCHES,
    PAPER_CS,
    build_context,
    java_class_name,
    write_starccm_macro,
)
from cfdsetup.stl import read_stl_ascii
from vehdyn.errors import ConfigError

ROOT = Path(__file__).resolve().parent.parent
VARIANTS = ("left", "right", "straight")


def _ctx(variant: str) -> CaseContext:
    raw = yaml.safe_load((ROOT / "cases" / "skidpad.yaml").read_text()) | {"mesh": {"preset": "coarse"}}
    if variant == "right":
        raw["operating_point"] = dict(raw["operating_point"], direction="right")
    if variant == "straight":
        raw["straight"] = True
    return prepare_case(CaseConfig.from_mapping(raw, (ROOT / "cases").resolve()))


@pytest.fixture(scope="module", params=VARIANTS)
def case(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    ctx = _ctx(request.param)
    out = tmp_path_factory.mktemp(f"star_{request.param}")
    files = write_starccm_macro(ctx, out)
    text = files[0].read_text(encoding="utf-8")
    return {"variant": request.param, "ctx": ctx, "out": out, "files": files, "text": text,
            "tree": javalang.parse.parse(text)}


# --- reading numbers back from the parsed Java ----------------------------------------------------

def _literal(node: Any) -> Any:
    """Value of a (possibly negated) Java literal node: float for numbers, str for string literals."""
    assert isinstance(node, javalang.tree.Literal), f"expected a literal, got {type(node).__name__}"
    v = node.value
    if v.startswith('"'):
        return v[1:-1]
    x = float(v)
    for op in node.prefix_operators or []:
        assert op in ("-", "+"), op
        x = -x if op == "-" else x
    return x


def _java_unescape(body: str) -> str:
    """Body of a Java string literal as javalang returns it (unicode escapes already decoded) -> the string."""
    table = {"n": "\n", "t": "\t", "r": "\r", '"': '"', "'": "'", "\\": "\\"}
    return re.sub(r"\\(.)", lambda m: table[m.group(1)], body)


def _doubles(node: Any) -> list[float]:
    """Values of ``new double[] {a, b, c}``."""
    assert isinstance(node, javalang.tree.ArrayCreator)
    return [_literal(e) for e in node.initializer.initializers]


def _method(tree: Any, name: str) -> Any:
    for _path, m in tree.filter(javalang.tree.MethodDeclaration):
        if m.name == name:
            return m
    raise AssertionError(f"method {name} not found")


def _calls(node: Any, member: str) -> list[Any]:
    return [c for _p, c in node.filter(javalang.tree.MethodInvocation) if c.member == member]


def _coordinate_systems(tree: Any) -> dict[str, dict[str, Any]]:
    body = _method(tree, "createCoordinateSystems")
    out = {}
    for kind in ("localCs", "axleCs"):
        for c in _calls(body, kind):
            name = _literal(c.arguments[0])
            out[name] = {"origin": _doubles(c.arguments[1]), "basis0": _doubles(c.arguments[2]),
                         "basis1": _doubles(c.arguments[3]), "kind": kind}
    return out


def _pose_calls(tree: Any) -> list[dict[str, Any]]:
    body = _method(tree, "applyPose")
    calls = []
    for _p, c in body.filter(javalang.tree.MethodInvocation):
        if c.member not in ("rotate", "translate"):
            continue
        parts_call = c.arguments[1]
        assert isinstance(parts_call, javalang.tree.MethodInvocation) and parts_call.member == "parts"
        d = {"kind": c.member, "cs": _literal(c.arguments[0]), "parts": [_literal(a) for a in parts_call.arguments]}
        if c.member == "rotate":
            d["axis"] = _doubles(c.arguments[2])
            d["angle"] = _literal(c.arguments[3])
        else:
            d["vector"] = _doubles(c.arguments[2])
        calls.append(d)
    return calls


def _rodrigues(v: np.ndarray, axis: list[float], angle: float, origin: list[float]) -> np.ndarray:
    """Right-hand rotation of points *v* by *angle* about *axis* through *origin* (independent of cfdsetup.pose)."""
    k = np.asarray(axis, dtype=float)
    k = k / np.linalg.norm(k)
    p = v - np.asarray(origin, dtype=float)
    c, s = math.cos(angle), math.sin(angle)
    p = p * c + np.cross(k, p) * s + np.outer(p @ k, k) * (1 - c)
    return p + np.asarray(origin, dtype=float)


# --- tests --------------------------------------------------------------------------------------

def test_macro_parses_and_names_the_paper_coordinate_systems(case: dict[str, Any]) -> None:
    tree = case["tree"]
    classes = [c for _p, c in tree.filter(javalang.tree.ClassDeclaration)]
    assert len(classes) == 1
    cls = classes[0]
    assert cls.name == "CsmSkidpad" and cls.extends.name == "StarMacro" and "public" in cls.modifiers
    assert case["files"][0].name == "CsmSkidpad.java"
    methods = {m.name: m for m in cls.methods}
    assert "public" in methods["execute"].modifiers
    for name in ("createParameters", "createCoordinateSystems", "importParts", "applyPose", "createPhysics",
                 "createRegion", "setBoundaries", "createMesh", "createReports"):
        assert "private" in methods[name].modifiers, name
    assert ("createRotatingFrame" in methods) is (case["variant"] != "straight")
    cs = _coordinate_systems(tree)
    for name in PAPER_CS[1:] + ("Axle_FL", "Axle_FR", "Axle_RL", "Axle_RR"):
        assert name in cs, name
    assert '"Laboratory"' in case["text"]  # STAR's lab system, by its name
    params = {_literal(c.arguments[0]): _literal(c.arguments[1]) for c in _calls(_method(tree, "createParameters"), "parameter")}
    ctx = case["ctx"]
    for k in ("Corner_Radius", "Angular_Velocity", "Speed", "Sideslip", "Roll", "Steer_Inner", "Steer_Outer"):
        assert k in params, k
    assert params["Corner_Radius"] == ctx.radius_m
    assert params["Angular_Velocity"] == ctx.omega_z_rad_s
    assert params["Speed"] == ctx.speed_m_s
    for w in ctx.pose.wheels:
        assert params[f"Wheel_Rate_{w.role[-2:]}"] == w.omega_rad_s
    # ITERATIONS constant = the OpenFOAM iteration count
    fields = {d.name: f for _p, f in tree.filter(javalang.tree.FieldDeclaration) for d in f.declarators}
    assert int(fields["ITERATIONS"].declarators[0].initializer.value) == ctx.cfg.openfoam.iterations


def test_pose_replayed_from_java_matches_posed_parts(case: dict[str, Any]) -> None:
    """The important one: rotate/translate numbers read from the Java, applied to the design STLs, give the posed parts."""
    ctx = case["ctx"]
    tree = case["tree"]
    cs = _coordinate_systems(tree)
    calls = _pose_calls(tree)
    ops = ctx.pose.operations
    assert [c["kind"] for c in calls] == [o.kind for o in ops]
    assert [c["parts"] for c in calls] == [list(o.parts) for o in ops]
    design = {n: read_stl_ascii((case["out"] / "geometry" / f"{n}.stl").read_text())[n] for n in ctx.design_parts}
    posed = {n: t.reshape(-1, 3).copy() for n, t in design.items()}
    for c in calls:
        for n in c["parts"]:
            if c["kind"] == "rotate":
                origin = cs[c["cs"]]["origin"]
                assert cs[c["cs"]]["basis0"] == [1.0, 0.0, 0.0] and cs[c["cs"]]["basis1"] == [0.0, 1.0, 0.0]
                posed[n] = _rodrigues(posed[n], c["axis"], c["angle"], origin)
            else:
                assert c["cs"] == "Laboratory"
                posed[n] = posed[n] + np.asarray(c["vector"])
    worst = 0.0
    for p in ctx.parts:
        ref = np.asarray(p.mesh.vertices)[np.asarray(p.mesh.faces)].reshape(-1, 3)
        worst = max(worst, float(np.abs(posed[p.name] - ref).max()))
        m = ctx.pose.matrices[p.name]
        d = np.asarray(ctx.design_parts[p.name][1].vertices)[np.asarray(ctx.design_parts[p.name][1].faces)].reshape(-1, 3)
        worst = max(worst, float(np.abs(posed[p.name] - (d @ m[:3, :3].T + m[:3, 3])).max()))
    assert worst <= 1e-9, f"STAR pose differs from the OpenFOAM STLs by {worst:.3g} m"


def test_design_stls_are_exact_copies_of_the_design_parts(case: dict[str, Any]) -> None:
    for name, (_role, m) in case["ctx"].design_parts.items():
        tri = read_stl_ascii((case["out"] / "geometry" / f"{name}.stl").read_text())[name]
        np.testing.assert_array_equal(tri, np.asarray(m.vertices)[np.asarray(m.faces)])


def test_wheel_axle_systems_and_rates(case: dict[str, Any]) -> None:
    ctx = case["ctx"]
    cs = _coordinate_systems(case["tree"])
    for w in ctx.pose.wheels:
        c = cs[f"Axle_{w.role[-2:]}"]
        assert c["kind"] == "axleCs"
        np.testing.assert_allclose(c["origin"], w.origin_m, rtol=0, atol=0)
        # local z = basis0 x basis1 is the axle (the wheel's left); positive rate = forward rolling
        np.testing.assert_allclose(np.cross(c["basis0"], c["basis1"]), w.axis, atol=1e-12)
        assert w.omega_rad_s > 0
    calls = _calls(_method(case["tree"], "setBoundaries"), "wheel")
    assert sorted((_literal(c.arguments[1]), _literal(c.arguments[2])) for c in calls) == \
        sorted((f"Axle_{w.role[-2:]}", f"Wheel_Rate_{w.role[-2:]}") for w in ctx.pose.wheels)


def test_force_directions_in_path_axes(case: dict[str, Any]) -> None:
    ctx = case["ctx"]
    body = _method(case["tree"], "createReports")
    reports = {_literal(c.arguments[0]): _doubles(c.arguments[1]) for c in _calls(body, "forceReport")}
    np.testing.assert_allclose(reports["Drag_N"], [-x for x in ctx.pose.path_tangent], atol=1e-12)
    np.testing.assert_allclose(reports["Side_N"], ctx.pose.to_centre, atol=1e-12)
    np.testing.assert_allclose(reports["Lift_N"], [0.0, 0.0, 1.0], atol=1e-12)
    if case["variant"] == "left":
        assert reports["Side_N"][0] < 0  # toward the turn centre at the origin, car at +R
    if case["variant"] == "right":
        assert reports["Side_N"][0] > 0
    assert "${Speed}" in case["text"] and "${Reference_Area}" in case["text"] and "CLA_m2" in case["text"]
    assert ("UserRotatingReferenceFrame" in case["text"]) is (case["variant"] != "straight")


def test_domain_stl_closed_and_named(case: dict[str, Any]) -> None:
    ctx = case["ctx"]
    solids = read_stl_ascii((case["out"] / "geometry" / "domain.stl").read_text())
    assert sorted(solids) == sorted(DOMAIN_PATCHES)
    tri = np.concatenate([solids[k] for k in DOMAIN_PATCHES])
    m = trimesh.Trimesh(vertices=tri.reshape(-1, 3), faces=np.arange(3 * len(tri)).reshape(-1, 3), process=True)
    assert m.is_watertight and m.volume > 0  # closed, outward normals
    s = ctx.sector
    if s.straight:
        exact = 2 * s.half_width_m * (s.length_up_m + s.length_down_m) * s.height_m
        assert m.volume == pytest.approx(exact, rel=1e-12)
        assert solids["inlet"][:, :, 1].min() == pytest.approx(s.length_up_m)
    else:
        lo, hi = s.theta_range()
        exact = 0.5 * (hi - lo) * (s.r_out_m ** 2 - s.r_in_m ** 2) * s.height_m
        assert m.volume == pytest.approx(exact, rel=2e-4)  # 1 deg facets
        inlet_c = solids["inlet"].reshape(-1, 3).mean(axis=0)
        ahead = s.path_angle(s.length_up_m)  # the inlet is the end face ahead of the car
        assert math.atan2(inlet_c[1], inlet_c[0]) % (2 * math.pi) == pytest.approx(ahead % (2 * math.pi), abs=1e-9)
    assert ctx.sector.contains(tri.reshape(-1, 3), tol=1e-9).all()


def test_writing_twice_gives_identical_bytes(case: dict[str, Any], tmp_path: Path) -> None:
    files = write_starccm_macro(case["ctx"], tmp_path)
    assert [p.relative_to(tmp_path) for p in files] == [p.relative_to(case["out"]) for p in case["files"]]
    for a, b in zip(files, case["files"], strict=True):
        assert a.read_bytes() == b.read_bytes(), a.name
    run = (tmp_path / "run_star.sh").read_text()
    assert "starccm+ -np" in run and "-batch CsmSkidpad.java" in run


def test_hostile_strings_cannot_escape_java_literals() -> None:
    # a quote, a backslash before a quote, a Java unicode escape of a quote (\\u0022 is decoded before lexing),
    # a comment opener, a newline, a tab and non-ASCII characters
    evil = 'geo"); System.exit(1); //\\" \\\\ \\u0022; \n\t\u00e9\u2603 */ "'
    src = f'class T {{ String s = "{java_string(evil)}"; }}'
    tree = javalang.parse.parse(src)
    fields = [f for _p, f in tree.filter(javalang.tree.FieldDeclaration)]
    assert len(fields) == 1 and len(list(tree.filter(javalang.tree.MethodInvocation))) == 0
    lit = fields[0].declarators[0].initializer.value
    assert _java_unescape(lit[1:-1]) == evil


def test_hostile_geometry_path_is_escaped_in_the_macro() -> None:
    ctx = _ctx("left")
    weird = 'we"ird\\dir'
    tpl = build_context(ctx, geometry_dir=weird)
    text = render("starccm", "csm_case.java.j2", **tpl)
    tree = javalang.parse.parse(text)
    paths = [_literal(c.arguments[0]) for c in _calls(_method(tree, "importParts"), "importStl")]
    decoded = [_java_unescape(p) for p in paths]
    assert f"{weird}/domain.stl" in decoded and f"{weird}/body.stl" in decoded


def test_class_name_and_bad_names() -> None:
    assert java_class_name("skidpad") == "CsmSkidpad"
    assert java_class_name("fsg_endurance_2024") == "CsmFsgEndurance2024"
    with pytest.raises(ConfigError, match="Java class name"):
        java_class_name('x"; class')


def test_prism_stacks_match_snappyhexmesh_per_part(case: dict[str, Any], tmp_path: Path) -> None:
    # issue 14: the same near-wall mesh in both codes. Each part's surface control in the macro asks for the
    # layer count snappyHexMeshDict gives that part, and a total thickness that is the geometric sum of the
    # macro's own near-wall thickness and stretching over that count (an independent recomputation)
    from cfdsetup.case import write_case

    out = write_case(case["ctx"], tmp_path / "c", previews=False)
    snappy = (out / "openfoam" / "system" / "snappyHexMeshDict").read_text()
    foam = {m.group(1): int(m.group(2)) for m in re.finditer(r"\n\s+(\w+)\n\s+\{\n\s+nSurfaceLayers (\d+);", snappy)}
    text = case["text"]

    def const(name: str) -> float:
        m = re.search(rf"static final (?:int|double) {name} = ([-+0-9.eE]+);", text)
        assert m, name
        return float(m.group(1))

    t1, r = const("PRISM_WALL_THICKNESS_M"), const("PRISM_STRETCHING")
    calls = _calls(_method(case["tree"], "createMesh"), "surfaceControl")
    star = {_literal(c.arguments[1]): (int(_literal(c.arguments[4])), float(_literal(c.arguments[5]))) for c in calls}
    assert foam and set(foam) == {n for n, (k, _) in star.items() if k > 0}
    for name, n in foam.items():
        k, total = star[name]
        assert k == n, name
        assert total == pytest.approx(t1 * (r**n - 1.0) / (r - 1.0), rel=1e-9), name
    assert foam["body"] > foam["front_wing"]  # the coarser surface cell gets the taller stack
    # a part given 0 layers gets none in STAR either: the surface control disables prisms on it (else STAR's
    # global stack would apply to it)
    body = text[text.index("private void surfaceControl("):text.index("private void volumeControl(")]
    assert re.search(r"else if \(PRISM_LAYERS > 0\) \{[^}]*PartsCustomPrismsOption\.Type\.DISABLE", body)


def test_wings_without_layers_in_both_codes(tmp_path: Path) -> None:
    # mesh.aero_layers false: no nSurfaceLayers entry for the wings in snappyHexMeshDict, 0 layers in the macro's
    # surface control for them (which then disables prisms there), the other walls unchanged
    import yaml

    from cfdsetup.case import prepare_case, write_case
    from cfdsetup.config import CaseConfig

    from .conftest import CASES

    raw = yaml.safe_load((CASES / "skidpad.yaml").read_text()) | {"mesh": {"preset": "coarse", "aero_layers": False}}
    out = write_case(prepare_case(CaseConfig.from_mapping(raw, CASES.resolve())), tmp_path / "c", previews=False)
    snappy = (out / "openfoam" / "system" / "snappyHexMeshDict").read_text()
    foam = {m.group(1): int(m.group(2)) for m in re.finditer(r"\n\s+(\w+)\n\s+\{\n\s+nSurfaceLayers (\d+);", snappy)}
    assert set(foam) == {"body", "wheel_FL", "wheel_FR", "wheel_RL", "wheel_RR"} and min(foam.values()) >= 2
    macro = next((out / "starccm").glob("*.java")).read_text()
    calls = dict(re.findall(r'surfaceControl\(mesh, "(\w+)", [^,]+, [^,]+, (\d+), ', macro))
    assert calls["front_wing"] == "0" and calls["rear_wing"] == "0"
    assert {n: int(calls[n]) for n in foam} == foam
    # the mesh mover's medial-axis walk is limited only when some walls are bare (snappyHexMeshDict.j2)
    assert re.search(r"walls without layers \(front_wing, rear_wing\)(?:.*\n){1,6}?\s+nMedialAxisIter 10;", snappy)


def test_medial_axis_limit_only_with_bare_walls(tmp_path: Path) -> None:
    # every wall layered (coarse's wings): no nMedialAxisIter, the mover as OpenFOAM's default
    import yaml

    from cfdsetup.case import prepare_case, write_case
    from cfdsetup.config import CaseConfig

    from .conftest import CASES

    raw = yaml.safe_load((CASES / "skidpad.yaml").read_text()) | {"mesh": {"preset": "coarse"}}
    out = write_case(prepare_case(CaseConfig.from_mapping(raw, CASES.resolve())), tmp_path / "c", previews=False)
    snappy = (out / "openfoam" / "system" / "snappyHexMeshDict").read_text()
    assert re.search(r"\n\s+front_wing\n\s+\{\n\s+nSurfaceLayers [1-9]", snappy)
    assert "nMedialAxisIter" not in snappy
