"""benchmarks/wing_split.py (the per-element split of docs/validation.md's session 20) against closed-form answers
on two wall faces written here: one on the front wing's main-element suction side, one on its first flap's."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from cfdsetup import democar
from cfdsetup.wingsections import wing_sections

from .bench_util import load_benchmark

ws = load_benchmark("wing_split")

HDR = "FoamFile\n{\n    version 2.0;\n    format ascii;\n    class %s;\n    object %s;\n}\n"
RHO, Q = 1.2, 60.0  # V = 10 m/s
WHEELBASE_M, HF_M, HR_M = 1.53, 0.035, 0.045
HALF_M = 0.1  # the faces are 0.2 m squares: only their centres decide the element, the side and the bins


def _suction_points() -> list[tuple[float, float]]:
    """(x, z) floor frame: the main element's lowest outline point (its suction peak region) and the first
    flap's lower-side outline point nearest mid-chord."""
    secs = wing_sections(democar.FRONT_WING)
    main = secs[0][np.argmin(secs[0][:, 1])]
    el = democar.FRONT_WING.elements[1]
    along, up = ws.chord_frame(el.incidence_deg)
    s = secs[1]
    le = s[np.argmax(s[:, 0])]
    xi = (s - le) @ along / el.chord_m
    lower = (s - le) @ up < 0.0
    flap = s[lower][np.argmin(np.abs(xi[lower] - 0.5))]
    return [(float(main[0]), float(main[1])), (float(flap[0]), float(flap[1]))]


def _pose(yaw_deg: float, roll_deg: float) -> np.ndarray:
    c, s = math.cos(math.radians(yaw_deg)), math.sin(math.radians(yaw_deg))
    rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    c, s = math.cos(math.radians(roll_deg)), math.sin(math.radians(roll_deg))
    rx = np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])
    m = np.eye(4)
    m[:3, :3] = rz @ rx
    m[:3, 3] = [12.0, -3.0, 0.004]
    return m


def _write_case(root: Path, pose: np.ndarray, u_name: str, straight: bool, p_kin: list[float],
                u_design: list[list[float]]) -> Path:
    """Two faces (patch front_wing), each the top of its own owner cell, normal +z in the design frame (out of
    the fluid, into the wing above it); points, U posed by *pose*."""
    r, t = pose[:3, :3], pose[:3, 3]
    pts = []
    for x, z in _suction_points():
        zd = z + democar.floor_z(x, WHEELBASE_M, HF_M, HR_M)  # floor frame to design frame
        pts += [(x - HALF_M, -HALF_M, zd), (x + HALF_M, -HALF_M, zd), (x + HALF_M, HALF_M, zd), (x - HALF_M, HALF_M, zd)]
    lab = np.array(pts) @ r.T + t
    mesh = root / "openfoam" / "constant" / "polyMesh"
    mesh.mkdir(parents=True)
    (mesh / "points").write_text(HDR % ("vectorField", "points") + f"\n{len(lab)}\n(\n"
                                 + "\n".join(f"({float(a)!r} {float(b)!r} {float(c)!r})" for a, b, c in lab) + "\n)\n")
    (mesh / "faces").write_text(HDR % ("faceList", "faces") + "\n2\n(\n4(0 1 2 3)\n4(4 5 6 7)\n)\n")
    (mesh / "owner").write_text(HDR % ("labelList", "owner") + "\n2\n(\n0\n1\n)\n")
    (mesh / "boundary").write_text(HDR % ("polyBoundaryMesh", "boundary") + "\n1\n(\n    front_wing\n    {\n"
                                   "        type wall;\n        nFaces 2;\n        startFace 0;\n    }\n)\n")
    tdir = root / "openfoam" / "500"
    tdir.mkdir()
    (tdir / "p").write_text(HDR % ("volScalarField", "p") + "dimensions [0 2 -2 0 0 0 0];\n"
                            f"internalField nonuniform List<scalar> 2({p_kin[0]!r} {p_kin[1]!r});\n"
                            "boundaryField\n{\n    front_wing\n    {\n        type zeroGradient;\n    }\n}\n")
    u_lab = np.array(u_design) @ r.T
    (tdir / u_name).write_text(HDR % ("volVectorField", u_name) + "dimensions [0 1 -1 0 0 0 0];\n"
                               "internalField nonuniform List<vector> 2\n(\n"  # one entry a line, as OpenFOAM writes
                               + "\n".join(f"({float(a)!r} {float(b)!r} {float(c)!r})" for a, b, c in u_lab) + "\n)\n;\n"
                               "boundaryField\n{\n}\n")
    (root / "manifest.json").write_text(json.dumps({
        "reference": {"air_density_kg_m3": RHO, "dynamic_pressure_pa": Q},
        "parts": {"front_wing": {"matrix": pose.tolist()}},
        "ride_height_m": {"front": HF_M, "rear": HR_M},
        "vehicle": {"wheelbase_m": WHEELBASE_M},
        "straight": straight}))
    return root


@pytest.mark.parametrize("yaw_deg, roll_deg, u_name, straight", [
    (0.0, 0.0, "U", True),  # a straight case at the design pose
    (17.0, 1.5, "Urel", False),  # an SRF turn, yawed and rolled: the pose must be undone exactly
])
def test_element_split_and_reversed_flow_are_the_closed_form(tmp_path, capsys, yaw_deg, roll_deg, u_name,
                                                             straight) -> None:
    pose = _pose(yaw_deg, roll_deg)
    # the main element's face: Cp -2.0, near-wall flow forward at 0.5 V (reversed); the flap's: Cp -0.8, the
    # flow rearward at 2 V (attached)
    case = _write_case(tmp_path / "c", pose, u_name, straight, [-100.0, -40.0],
                       [[5.0, 0.0, 0.0], [-20.0, 0.0, -1.0]])
    ws.main([str(case), "--patch", "front_wing"])
    out = capsys.readouterr().out
    area = (2 * HALF_M) ** 2
    # lift is the lab's z: CLA = -Cp S n_z, n_z the design +z normal taken into the lab (roll tilts it)
    nz = pose[2, 2]
    main, flap = 2.0 * area * nz, 0.8 * area * nz
    assert f"pressure CLA {main + flap:+.3f} m^2 (endplates and tips +0.000)" in out
    assert f"element 0 (NACA 6412, 0.30 m, 5 deg): CLA {main:+.3f}, suction side {main:+.3f}, " \
           "reversed near-wall flow on 100 % of it" in out
    assert f"element 1 (NACA 4412, 0.14 m, 25 deg): CLA {flap:+.3f}, suction side {flap:+.3f}, " \
           "reversed near-wall flow on 0 % of it" in out
    assert "element 2 (NACA 4412, 0.09 m, 42 deg): CLA +0.000, suction side +0.000" in out
    # u along the chord (rearward, (-cos a, sin a) in (x, z)) over V = 10 m/s
    u_main = -5.0 * math.cos(math.radians(5.0)) / 10.0
    u_flap = (20.0 * math.cos(math.radians(25.0)) - 1.0 * math.sin(math.radians(25.0))) / 10.0
    assert f"Cp -2.00, u_chord/V {u_main:+.2f}, reversed 100 %" in out
    assert f"Cp -0.80, u_chord/V {u_flap:+.2f}, reversed   0 %" in out
    # both face centres are at y = 0: the span bin 0.0..0.1 m holds everything, the main element reversed
    assert f"y +0.00..+0.10 m: {main:+.3f} {flap:+.3f} +0.000   main reversed 100 %" in out


def test_an_mrf_turn_is_refused(tmp_path) -> None:
    # an MRF case's U is absolute outside the car's zone: the reversed-flow test would be meaningless
    case = _write_case(tmp_path / "c", _pose(0.0, 0.0), "U", False, [-100.0, -40.0], [[5.0, 0.0, 0.0]] * 2)
    with pytest.raises(SystemExit, match="not relative to the car"):
        ws.main([str(case), "--patch", "front_wing"])
