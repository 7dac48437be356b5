"""cfdsetup.foamio's scalar-field reader and the posed car's axes, against hand-written fields and a car posed by
a known yaw, pitch and roll."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from cfdsetup.foamio import car_axes, read_internal_scalars, read_internal_vectors
from vehdyn.errors import DataError

HDR = "FoamFile\n{\n    format ascii;\n    class volScalarField;\n    object p;\n}\n// * * * //\n"
BND = "boundaryField\n{\n    ground\n    {\n        type zeroGradient;\n    }\n}\n"


def _field(tmp_path: Path, internal: str) -> Path:
    p = tmp_path / "p"
    p.write_text(HDR + f"internalField {internal};\n" + BND)
    return p


def test_read_internal_scalars_uniform_and_nonuniform(tmp_path: Path) -> None:
    assert read_internal_scalars(_field(tmp_path, "uniform -2.5e-1")).tolist() == [-0.25]
    # as OpenFOAM writes it: the count on its own line, one value a line
    got = read_internal_scalars(_field(tmp_path, "nonuniform List<scalar> \n3\n(\n1.5\n-2e+01\n0\n)\n"))
    assert got.tolist() == [1.5, -20.0, 0.0]


@pytest.mark.parametrize("internal, match", [("nonuniform List<scalar> 3\n(\n1\n2\n)\n", "expected 3 scalars, read 2"),
                                             ("nonuniform List<vector> 1\n((1 2 3))\n", "cannot parse")])
def test_read_internal_scalars_refuses_what_it_cannot_read(tmp_path: Path, internal: str, match: str) -> None:
    with pytest.raises(DataError, match=match):
        read_internal_scalars(_field(tmp_path, internal))
    (tmp_path / "q").write_text(HDR + BND)
    with pytest.raises(DataError, match="no internalField"):
        read_internal_scalars(tmp_path / "q")


def test_read_internal_vectors_shares_the_scalar_reader(tmp_path: Path) -> None:
    # the vector reader is the same parser with three components: uniform, nonuniform as OpenFOAM writes it
    # (count on its own line, one "(x y z)" a line), a short list, and a uniform value of the wrong width
    assert read_internal_vectors(_field(tmp_path, "uniform (1 -2 3e-1)")).tolist() == [[1.0, -2.0, 0.3]]
    got = read_internal_vectors(_field(tmp_path, "nonuniform List<vector> \n2\n(\n(1 2 3)\n(-4 5e1 6)\n)\n"))
    assert got.tolist() == [[1.0, 2.0, 3.0], [-4.0, 50.0, 6.0]]
    with pytest.raises(DataError, match="expected 2 vectors, read 1"):
        read_internal_vectors(_field(tmp_path, "nonuniform List<vector> 2\n(\n(1 2 3)\n)\n"))
    with pytest.raises(DataError, match="2 components, a vector has 3"):
        read_internal_vectors(_field(tmp_path, "uniform (1 2)"))


def _rot(axis: str, a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return {"x": np.array([[1, 0, 0], [0, c, -s], [0, s, c]]), "y": np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]]),
            "z": np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])}[axis]


def test_car_axes_of_a_yawed_pitched_rolled_car() -> None:
    # design-frame wheel centres (front axle at x = 0, wheelbase 1.53 m, tracks 1.22 / 1.18 m), posed by yaw 30 deg,
    # pitch 2 deg and roll 1.5 deg about the front axle's centre, then moved to (5, -3, 0.2)
    wheels = {"wheel_FL": (0.0, 0.61), "wheel_FR": (0.0, -0.61), "wheel_RL": (-1.53, 0.59), "wheel_RR": (-1.53, -0.59)}
    r = _rot("z", math.radians(30.0)) @ _rot("y", math.radians(2.0)) @ _rot("x", math.radians(1.5))
    at = np.array([5.0, -3.0, 0.2])
    man = {"wheels": {n: {"origin_m": (at + r @ [x, y, 0.0]).tolist()} for n, (x, y) in wheels.items()}}
    origin, ex, ey = car_axes(man)
    assert origin == pytest.approx(at, abs=1e-12)
    # forward and left are the yaw's, in the ground plane, whatever the pitch and roll
    assert ex == pytest.approx([math.cos(math.radians(30)), math.sin(math.radians(30)), 0.0], abs=1e-12)
    assert ey == pytest.approx([-math.sin(math.radians(30)), math.cos(math.radians(30)), 0.0], abs=1e-12)
    # a station on the car: the rear axle's centre lies a wheelbase behind (to cos(pitch): the stations are horizontal)
    rear = 0.5 * (np.array(man["wheels"]["wheel_RL"]["origin_m"]) + man["wheels"]["wheel_RR"]["origin_m"])
    assert (rear - origin) @ ex == pytest.approx(-1.53 * math.cos(math.radians(2.0)), abs=1e-12)
