"""benchmarks/gap_flow.py (the ground-gap map of docs/validation.md's session 15) against hand-computed answers
on a three-cell case written here."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from .bench_util import load_benchmark

gf = load_benchmark("gap_flow")

HDR = "FoamFile\n{\n    version 2.0;\n    format ascii;\n    class %s;\n    object %s;\n}\n"
BND = "boundaryField\n{\n    ground\n    {\n        type zeroGradient;\n    }\n}\n"
# the axles run along x at y = 1.5 (front) and y = 0 (rear): forward is +y, left (z x forward) is -x
CELLS = [(-0.3, 1.0, 0.01), (0.2, 1.0, 0.01), (0.0, 1.0, 0.2)]  # two in the 3-30 mm band, one above it
UREL = [(0.0, -5.5, 0.0), (0.0, 2.0, 0.0), (0.0, -9.0, 0.0)]  # rearward 5.5 m/s, forward 2 m/s, above the band


def _vec(rows) -> str:
    # as OpenFOAM writes it: the count, then one vector a line
    return f"nonuniform List<vector> \n{len(rows)}\n(\n" + "\n".join(f"({x} {y} {z})" for x, y, z in rows) + "\n)\n"


def _write_case(root: Path, p_field: str) -> Path:
    foam = root / "openfoam"
    (foam / "0").mkdir(parents=True)
    (foam / "0" / "C").write_text(HDR % ("volVectorField", "C") + f"internalField {_vec(CELLS)};\n" + BND)
    t = foam / "500"
    t.mkdir()
    (t / "Urel").write_text(HDR % ("volVectorField", "Urel") + f"internalField {_vec(UREL)};\n" + BND)
    (t / "p").write_text(HDR % ("volScalarField", "p") + f"internalField {p_field};\n" + BND)
    wheels = {n: {"origin_m": [x, y, 0.2]} for n, x, y in
              (("wheel_FL", -0.6, 1.5), ("wheel_FR", 0.6, 1.5), ("wheel_RL", -0.6, 0.0), ("wheel_RR", 0.6, 0.0))}
    # q = 60 Pa at rho 1.2 kg/m^3: V = 10 m/s; Cp = p rho / q = p / 50
    (root / "manifest.json").write_text(json.dumps({"reference": {"air_density_kg_m3": 1.2, "dynamic_pressure_pa": 60.0},
                                                    "wheels": wheels}))
    return root


def test_gap_cells_in_the_car_frame(tmp_path) -> None:
    case = _write_case(tmp_path / "c", "nonuniform List<scalar> \n3\n(\n-25\n10\n0\n)\n")
    cells, rows, time = gf.gap_table(case)
    assert time == "500"  # the latest (only) time folder
    assert len(cells["s"]) == 2  # the cell 0.2 m up is out of the band
    assert cells["s"] == pytest.approx([-0.5, -0.5])  # 0.5 m behind the front axle
    assert cells["y"] == pytest.approx([0.3, -0.2])  # -x is left
    assert cells["u_v"] == pytest.approx([0.55, -0.2])  # rearward / V; the second flows forward
    assert cells["cp"] == pytest.approx([-0.5, 0.2])
    (r,) = rows
    assert r["s_lo"] == pytest.approx(-0.5) and r["n"] == 2
    assert r["u_v"] == pytest.approx(0.175) and r["u_v_min"] == pytest.approx(-0.2)
    assert r["u_v_left"] == pytest.approx(0.55) and r["u_v_right"] == pytest.approx(-0.2)
    assert r["cp"] == pytest.approx(-0.15)


def test_uniform_pressure_and_the_map(tmp_path, capsys) -> None:
    case = _write_case(tmp_path / "c", "uniform -5")
    png = tmp_path / "gap.png"
    gf.main([str(case), "--png", str(png), "--half-width-m", "0.25"])  # the right-hand cell (y -0.2) only
    out = capsys.readouterr().out
    assert "2 cells 3-30 mm above the ground" in out
    assert "  -0.50 m          1 -0.20 (-0.20) -0.100" in out  # Cp -5 / 50
    assert png.stat().st_size > 10_000  # a rendered figure, not an empty file
