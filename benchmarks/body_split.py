"""Where a part's lift comes from: the pressure force on one wall patch split by region (diagnostic).

Reads a finished csm OpenFOAM case (ASCII polyMesh and the latest reconstructed time), integrates the
pressure force on one patch face by face, and splits it into the underside (faces whose outward normal
points down, below ``--underside-max-z``) ahead of and behind a station along the car, and the rest.
Along-car stations come from the manifest's wheel centres (origin at the front axle, +forward), so the
split works in the lab frame of a turn or a straight case alike.

    python benchmarks/body_split.py runs/s8/medium            # the body, diffuser kink at -1.07 m
    python benchmarks/body_split.py runs/s8/medium --patch rear_wing --underside-max-z 2

Only the pressure part (the forces function object adds the viscous part, ~1 % of a part's lift here);
the total is printed next to the pressure sum of the whole patch so the split can be checked against
postProcessing/forces_<patch>. CLA is -F_z / q with q = 1/2 rho V^2 at the case's reference speed
(kinematic p times the case's rhoInf).
"""

from __future__ import annotations

import argparse
import json
import re
from pathlib import Path

import numpy as np

from cfdsetup.democar import DIFFUSER_KINK_X_M
from cfdsetup.foamio import car_axes, latest_time, read_internal_scalars
from cfdsetup.results import read_forces
from vehdyn.errors import DataError


def _list(text: str) -> tuple[int, str]:
    """The outermost list of an ASCII OpenFOAM file (after the FoamFile header): its declared size and contents."""
    text = re.sub(r"//.*", "", text)
    head = text.index("FoamFile")
    start = text.index("}", head) + 1
    m = re.search(r"\n\s*(\d+)\s*\n\s*\(", text[start:])
    if m is None:
        raise ValueError("no list found")
    i0 = start + m.end()
    return int(m.group(1)), text[i0:text.rindex(")")]


def _body(text: str) -> str:
    """The outermost list's contents of an ASCII OpenFOAM file."""
    return _list(text)[1]


def read_points(path: Path) -> np.ndarray:
    return np.array(re.sub(r"[()]", " ", _body(path.read_text())).split(), dtype=float).reshape(-1, 3)


def read_faces(path: Path) -> list[np.ndarray]:
    """An ASCII faceList. OpenFOAM writes a face of up to 10 points as ``n(a b ...)`` and a longer one over
    several lines (``n``, ``(``, one label a line, ``)``); both are read, and the count is checked against
    the file's own (a face skipped would pair every later face with another face's owner and value)."""
    declared, body = _list(path.read_text())
    faces: list[np.ndarray] = []
    for m in re.finditer(r"(\d+)\s*\(([^()]*)\)", body):
        f = np.array(m.group(2).split(), dtype=np.int64)
        if len(f) != int(m.group(1)):
            raise ValueError(f"{path}: face {len(faces)} declares {m.group(1)} points, lists {len(f)}")
        faces.append(f)
    if len(faces) != declared:
        raise ValueError(f"{path}: read {len(faces)} faces, the file declares {declared}")
    return faces


def read_patch(boundary: Path, name: str) -> tuple[int, int]:
    text = boundary.read_text()
    m = re.search(rf"\n\s*{re.escape(name)}\s*\{{([^}}]*)\}}", text)
    if m is None:
        raise SystemExit(f"patch {name!r} not in {boundary}")
    n = int(re.search(r"nFaces\s+(\d+)", m.group(1)).group(1))  # type: ignore[union-attr]
    s = int(re.search(r"startFace\s+(\d+)", m.group(1)).group(1))  # type: ignore[union-attr]
    return s, n


def read_patch_field(path: Path, patch: str, n: int, owner: np.ndarray) -> np.ndarray:
    """The patch's face values; a zeroGradient patch (no ``value`` written) takes its cells' values."""
    text = re.sub(r"//.*", "", path.read_text())
    bf = text[text.index("boundaryField"):]
    m = re.search(rf"\n\s*{re.escape(patch)}\s*\{{", bf)
    if m is None:
        raise SystemExit(f"patch {patch!r} not in {path}")
    block = bf[m.end():]
    block = block[:block.index("}")]
    u = re.search(r"value\s+uniform\s+([-+\deE.]+)", block)
    if u:
        return np.full(n, float(u.group(1)))
    lm = re.search(r"nonuniform\s+List<scalar>\s*(\d+)\s*\(([^)]*)\)", block)
    if lm is not None:
        return np.array(lm.group(2).split(), dtype=float)
    if "zeroGradient" not in block:
        raise SystemExit(f"no value for {patch} in {path}")
    cells = read_internal_scalars(path)
    return cells[owner] if cells.size > 1 else np.full(n, cells[0])


def face_vectors(points: np.ndarray, faces: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Area vectors (as OpenFOAM: right-hand rule on the face's point order) and centroids (fan average)."""
    sf = np.zeros((len(faces), 3))
    cf = np.zeros((len(faces), 3))
    for i, f in enumerate(faces):
        p = points[f]
        c0 = p.mean(axis=0)
        a = np.cross(p - c0, np.roll(p, -1, axis=0) - c0)
        sf[i] = 0.5 * a.sum(axis=0)
        cf[i] = c0
    return sf, cf


def read_patch_pressure(foam: Path, patch: str) -> tuple[Path, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(the latest time folder, face area vectors, face centres, owner cells, kinematic pressure) of one wall patch
    of a finished case (ASCII polyMesh, reconstructed fields)."""
    t = latest_time(foam)
    if not (t / "p").is_file():
        raise SystemExit(f"{t}: no p field (reconstructPar -latestTime first)")
    mesh = foam / "constant" / "polyMesh"
    start, n = read_patch(mesh / "boundary", patch)
    sf, cf = face_vectors(read_points(mesh / "points"), read_faces(mesh / "faces")[start:start + n])
    owner = np.array(_body((mesh / "owner").read_text()).split(), dtype=np.int64)[start:start + n]
    return t, sf, cf, owner, read_patch_field(t / "p", patch, n, owner)


def logged_pressure_force(foam: Path, patch: str, time: str) -> np.ndarray | None:
    """The pressure force [N] that the case's ``forces_<patch>`` function object logged at *time* (the
    check on the face-by-face sum: both use the same face values), or None when it is not logged. Read
    with :func:`cfdsetup.results.read_forces`, so a continued run's ``force_<time>.dat`` counts too."""
    try:
        h = read_forces(foam, f"forces_{patch}")
    except DataError:
        return None
    hit = np.flatnonzero(h.iteration == float(time))
    if not hit.size or h.pressure_force_n is None or not np.isfinite(h.pressure_force_n[hit[-1]]).all():
        return None
    return np.array(h.pressure_force_n[hit[-1]])


def _bins(s: np.ndarray, width: float) -> np.ndarray:
    """Bin edges of *width* covering the stations *s*, the largest one too (bins are [lo, hi)); none for no stations."""
    if not s.size:
        return np.zeros(0)
    return np.arange(np.floor(s.min() / width), np.floor(s.max() / width) + 2) * width


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("case", type=Path, help="csm case directory (holds manifest.json and openfoam/)")
    ap.add_argument("--patch", default="body")
    ap.add_argument("--underside-max-z", type=float, default=0.25, help="underside faces lie below this [m]")
    ap.add_argument("--kink-m", type=float, default=DIFFUSER_KINK_X_M,
                    help="along-car station splitting the underside [m] (default: the demo car's diffuser kink)")
    ap.add_argument("--bin-m", type=float, default=0.1, help="bin width of the along-car table [m]")
    ap.add_argument("--centre-half-width-m", type=float, default=0.24,
                    help="the rest's table: faces within this of the car's centre plane count as the centre "
                         "(the demo car's monocoque, driver and keel), the others as outboard (sidepods) [m]")
    a = ap.parse_args(argv)
    man = json.loads((a.case / "manifest.json").read_text())
    foam = a.case / "openfoam"
    t, sf, cf, _, p = read_patch_pressure(foam, a.patch)
    rho = float(man["reference"]["air_density_kg_m3"])
    q = float(man["reference"]["dynamic_pressure_pa"])  # CLA = -F_z / q [m^2], whatever the reference area
    front, ex, ey = car_axes(man)
    s = (cf - front) @ ex
    f = rho * p[:, None] * sf  # boundary Sf points out of the fluid (into the part): force on the part
    cla = -f[:, 2] / q
    n_hat = sf / np.linalg.norm(sf, axis=1)[:, None]
    under = (n_hat[:, 2] > 0.5) & (cf[:, 2] < a.underside_max_z)  # into the part = up: a downward-facing face
    print(f"{a.case} patch {a.patch} at time {t.name}: {len(p)} faces, pressure CLA {cla.sum():+.3f} m^2")
    logged = logged_pressure_force(foam, a.patch, t.name)
    if logged is not None:
        print(f"  (forces_{a.patch} logged pressure CLA {-logged[2] / q:+.3f} m^2 at {t.name}: the sums must agree)")
    for name, m in (("underside ahead of the kink", under & (s >= a.kink_m)),
                    ("underside behind the kink", under & (s < a.kink_m)), ("everything else", ~under)):
        print(f"  {name:30s} {cla[m].sum():+.3f} m^2  ({m.sum()} faces, {np.abs(sf[m]).sum(axis=0)[2]:.3f} m^2 plan)")
    print(f"  underside Cp along the car (s from the front axle, bins of {a.bin_m} m; Cp area-weighted):")
    edges = _bins(s[under], a.bin_m)
    for lo, hi in zip(edges[:-1], edges[1:], strict=True):
        m = under & (s >= lo) & (s < hi)
        if m.any():
            area = sf[m, 2].sum()
            print(f"    s {lo:+.2f}..{hi:+.2f} m: Cp {np.sum(p[m] * sf[m, 2]) / area * rho / q:+.3f}, "
                  f"CLA {cla[m].sum():+.3f}, min gap {cf[m, 2].min() * 1000:.0f} mm")
    # where the rest (upper surfaces, sides, sidepods, driver) lifts: along the car, centre and outboard
    centre = np.abs((cf - front) @ ey) < a.centre_half_width_m
    rest = ~under
    print(f"  everything else along the car (CLA per bin; centre: |y| < {a.centre_half_width_m} m from the centre plane):")
    edges = _bins(s[rest], a.bin_m)
    for lo, hi in zip(edges[:-1], edges[1:], strict=True):
        m = rest & (s >= lo) & (s < hi)
        if m.any():
            print(f"    s {lo:+.2f}..{hi:+.2f} m: centre {cla[m & centre].sum():+.3f}, "
                  f"outboard {cla[m & ~centre].sum():+.3f}, highest face centre {cf[m, 2].max():.2f} m")
    print(f"  everything else: centre {cla[rest & centre].sum():+.3f}, outboard {cla[rest & ~centre].sum():+.3f} m^2")


if __name__ == "__main__":
    main()
