"""benchmarks/body_split.py (the diagnostic docs/validation.md's session 8 body split comes from) against
closed-form answers on a one-cell OpenFOAM case written here."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from .bench_util import load_benchmark

bs = load_benchmark("body_split")

HDR = "FoamFile\n{\n    version 2.0;\n    format ascii;\n    class %s;\n    object %s;\n}\n"
# unit cube cell, z from 0.01 to 1.01 (a ground gap below); faces ordered as OpenFOAM wants them for a
# boundary: right-hand rule gives the normal out of the fluid. Face 0 is the top (z = 1.01): it is the patch
# "body" (a part above the cell, its lower face), the other five are "rest".
PTS = [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0), (0, 0, 1), (1, 0, 1), (1, 1, 1), (0, 1, 1)]
FACES = [(4, 5, 6, 7), (0, 3, 2, 1), (0, 1, 5, 4), (1, 2, 6, 5), (2, 3, 7, 6), (3, 0, 4, 7)]


def _write_case(root: Path, p_body: str, p_internal: str) -> Path:
    mesh = root / "openfoam" / "constant" / "polyMesh"
    mesh.mkdir(parents=True)
    pts = "\n".join(f"({x} {y} {z + 0.01})" for x, y, z in PTS)
    (mesh / "points").write_text(HDR % ("vectorField", "points") + f"\n8\n(\n{pts}\n)\n")
    fcs = "\n".join(f"4({' '.join(map(str, f))})" for f in FACES)
    (mesh / "faces").write_text(HDR % ("faceList", "faces") + f"\n6\n(\n{fcs}\n)\n")
    (mesh / "owner").write_text(HDR % ("labelList", "owner") + "\n6\n(\n0\n0\n0\n0\n0\n0\n)\n")
    (mesh / "boundary").write_text(HDR % ("polyBoundaryMesh", "boundary") + "\n2\n(\n"
                                   "    body\n    {\n        type wall;\n        nFaces 1;\n        startFace 0;\n    }\n"
                                   "    rest\n    {\n        type wall;\n        nFaces 5;\n        startFace 1;\n    }\n)\n")
    t = root / "openfoam" / "100"
    t.mkdir()
    (t / "p").write_text(HDR % ("volScalarField", "p") + f"dimensions [0 2 -2 0 0 0 0];\ninternalField {p_internal};\n"
                         f"boundaryField\n{{\n    body\n    {{\n{p_body}\n    }}\n"
                         "    rest\n    {\n        type zeroGradient;\n    }\n}\n")
    wheels = {n: {"origin_m": [0.0, y, 0.2]} for n, y in
              (("wheel_FL", 1.5), ("wheel_FR", 1.5), ("wheel_RL", 0.0), ("wheel_RR", 0.0))}
    (root / "manifest.json").write_text(json.dumps({"reference": {"air_density_kg_m3": 1.2, "dynamic_pressure_pa": 60.0},
                                                    "wheels": wheels}))
    return root


def test_face_vectors_of_a_closed_cell() -> None:
    sf, cf = bs.face_vectors(np.array(PTS, dtype=float), [np.array(f) for f in FACES])
    assert np.linalg.norm(sf, axis=1) == pytest.approx(np.ones(6), abs=1e-15)  # unit faces
    assert sf.sum(axis=0) == pytest.approx(np.zeros(3), abs=1e-15)  # a closed surface's area vectors cancel
    assert sf[0] == pytest.approx([0.0, 0.0, 1.0]) and cf[0] == pytest.approx([0.5, 0.5, 1.0])


@pytest.mark.parametrize("p_body, p_internal, p_face", [
    ("        type fixedValue;\n        value uniform -10;", "uniform 3", -10.0),  # the face's own value
    ("        type zeroGradient;", "nonuniform List<scalar> 1(-7.5)", -7.5),  # zeroGradient: the cell's value
    ("        type zeroGradient;", "uniform -4", -4.0),
])
def test_underside_lift_is_the_closed_form(tmp_path, capsys, p_body, p_internal, p_face) -> None:
    case = _write_case(tmp_path / "c", p_body, p_internal)
    bs.main([str(case), "--underside-max-z", "2", "--kink-m", "-5"])
    out = capsys.readouterr().out
    # the body's lower face (area 1 m^2, normal out of the fluid +z): F_z = rho p S_z, CLA = -F_z / q
    cla = -1.2 * p_face * 1.0 / 60.0
    assert f"pressure CLA {cla:+.3f} m^2" in out
    assert f"underside ahead of the kink    {cla:+.3f} m^2  (1 faces" in out
    assert "everything else                +0.000 m^2  (0 faces" in out


@pytest.mark.parametrize("half_width_m, where", [(0.24, "outboard"), (0.6, "centre")])
def test_upper_body_table_splits_centre_and_outboard(tmp_path, capsys, half_width_m, where) -> None:
    # the same face counted as "everything else" (underside only below 0.5 m): 1.0 m behind the front axle and
    # 0.5 m off the centre plane (the manifest's axles run along y at x = 0), so outboard of a 0.24 m centre
    # band and inside a 0.6 m one
    case = _write_case(tmp_path / "c", "        type fixedValue;\n        value uniform -10;", "uniform 3")
    bs.main([str(case), "--underside-max-z", "0.5", "--centre-half-width-m", str(half_width_m)])
    out = capsys.readouterr().out
    cla = -1.2 * -10.0 * 1.0 / 60.0
    centre, outboard = (cla, 0.0) if where == "centre" else (0.0, cla)
    assert f"s -1.00..-0.90 m: centre {centre:+.3f}, outboard {outboard:+.3f}" in out
    assert f"everything else: centre {centre:+.3f}, outboard {outboard:+.3f} m^2" in out


def test_faces_of_more_than_ten_points_are_read(tmp_path) -> None:
    # OpenFOAM writes a face of more than 10 points over several lines (count, "(", a label a line, ")").
    # The first reader skipped them, so every later face was paired with another face's owner and value:
    # the front wing's pressure sum on a medium skidpad read 0.461 m^2 against the logged 0.750.
    long_face = list(range(12))
    text = HDR % ("faceList", "faces") + "\n3\n(\n4(0 1 2 3)\n12\n(\n" + "\n".join(map(str, long_face)) + "\n)\n3(4 5 6)\n)\n"
    (tmp_path / "faces").write_text(text)
    faces = bs.read_faces(tmp_path / "faces")
    assert [f.tolist() for f in faces] == [[0, 1, 2, 3], long_face, [4, 5, 6]]
    (tmp_path / "bad").write_text(text.replace("\n3\n(\n4(", "\n4\n(\n4("))  # declares one face more than it lists
    with pytest.raises(ValueError, match="read 3 faces, the file declares 4"):
        bs.read_faces(tmp_path / "bad")


def test_logged_pressure_force_is_read_at_the_time(tmp_path) -> None:
    d = tmp_path / "postProcessing" / "forces_body" / "0"
    d.mkdir(parents=True)
    (d / "force.dat").write_text("# Time total pressure viscous\n"
                                 "99\t(1 2 3)\t(0.5 1.5 2.5)\t(0.5 0.5 0.5)\n"
                                 "100\t(1 2 -30)\t(0.9 1.9 -29.5)\t(0.1 0.1 -0.5)\n")
    (d / "moment.dat").write_text("# Time total pressure viscous\n99\t(0 0 0)\t(0 0 0)\t(0 0 0)\n"
                                  "100\t(0 0 0)\t(0 0 0)\t(0 0 0)\n")
    assert bs.logged_pressure_force(tmp_path, "body", "100") == pytest.approx([0.9, 1.9, -29.5])
    assert bs.logged_pressure_force(tmp_path, "body", "101") is None
    assert bs.logged_pressure_force(tmp_path, "front_wing", "100") is None
    # a continued run (Allrun NP continue) logs into force_<time>.dat beside the old file: read too
    (d / "force_100.dat").write_text("# Time total pressure viscous\n"
                                     "101\t(1 2 -31)\t(0.8 1.8 -30.5)\t(0.2 0.2 -0.5)\n")
    (d / "moment_100.dat").write_text("# Time total pressure viscous\n101\t(0 0 0)\t(0 0 0)\t(0 0 0)\n")
    assert bs.logged_pressure_force(tmp_path, "body", "101") == pytest.approx([0.8, 1.8, -30.5])
