"""Minimal readers for OpenFOAM ASCII output (internal fields, time folders) and the posed car's axes."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from vehdyn.errors import DataError

_TIME = re.compile(r"^[0-9]+(\.[0-9]+)?(e[-+]?[0-9]+)?$")


def latest_time(case_dir: Path) -> Path:
    """The latest time folder (other than 0) of a case."""
    times = [p for p in Path(case_dir).iterdir() if p.is_dir() and _TIME.match(p.name) and float(p.name) > 0]
    if not times:
        raise DataError(f"{case_dir}: no time folder with results")
    return max(times, key=lambda p: float(p.name))


def _read_internal(path: Path, kind: str, width: int) -> NDArray[np.float64]:
    """internalField of an ASCII vol<kind>Field as an (n, width) array; a uniform field gives n = 1.

    kind is OpenFOAM's element type ("vector", "scalar"), width its component count (3, 1)."""
    text = Path(path).read_text()
    i = text.find("internalField")
    if i < 0:
        raise DataError(f"{path}: no internalField")
    num = r"[-+\deE.]+"
    value = r"\(([^)]*)\)" if width > 1 else rf"({num})"
    m = re.match(rf"internalField\s+uniform\s*{value}", text[i:i + 200])
    if m:
        vals = m.group(1).split()
        if len(vals) != width:
            raise DataError(f"{path}: uniform internalField has {len(vals)} components, a {kind} has {width}")
        return np.array([float(x) for x in vals]).reshape(1, width)
    m = re.match(rf"internalField\s+nonuniform\s+List<{kind}>\s*(\d+)\s*\(", text[i:])
    if not m:
        raise DataError(f"{path}: cannot parse internalField")
    n = int(m.group(1))
    start = i + m.end()
    # the list ends at the first ")" that is not a vector's own: ")\n)" for vectors, ")" for scalars
    end = (text.index(")\n)", start) + 1 if n else start) if width > 1 else text.index(")", start)
    arr = np.array(text[start:end].replace("(", " ").replace(")", " ").split(), dtype=float)
    if arr.size != width * n:
        raise DataError(f"{path}: expected {n} {kind}s, read {arr.size / width:g}")
    return arr.reshape(n, width)


def read_internal_vectors(path: Path) -> NDArray[np.float64]:
    """internalField of an ASCII volVectorField as an (n, 3) array (uniform fields give shape (1, 3))."""
    return _read_internal(path, "vector", 3)


def read_internal_scalars(path: Path) -> NDArray[np.float64]:
    """internalField of an ASCII volScalarField as an (n,) array (a uniform field gives shape (1,))."""
    return _read_internal(path, "scalar", 1)[:, 0]


def car_axes(man: dict[str, Any]) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """(front-axle centre, ex forward, ey left) of the posed car from a case manifest's wheel centres, lab axes.

    ex and ey lie in the ground plane (z = 0 components) whatever the pose's roll and pitch, so that a station
    s = (x - origin) . ex is the design frame's x (from the front axle, + forward) for a turn and a straight alike."""
    w = {k: np.asarray(v["origin_m"], dtype=float) for k, v in man["wheels"].items()}
    front = 0.5 * (w["wheel_FL"] + w["wheel_FR"])
    ex = front - 0.5 * (w["wheel_RL"] + w["wheel_RR"])
    ex[2] = 0.0
    ex /= np.linalg.norm(ex)
    return front, ex, np.array([-ex[1], ex[0], 0.0])


def max_lab_speed(case_dir: Path, omega_z_rad_s: float) -> float:
    """Largest |U| in the lab frame over the cells of the latest time (SRF: Urel + Ω×r; else U)."""
    t = latest_time(case_dir)
    c = read_internal_vectors(Path(case_dir) / "0" / "C")
    if (t / "Urel").is_file():
        u = read_internal_vectors(t / "Urel") + np.cross([0.0, 0.0, omega_z_rad_s], c)
    else:
        u = read_internal_vectors(t / "U")
    return float(np.linalg.norm(u, axis=1).max())
