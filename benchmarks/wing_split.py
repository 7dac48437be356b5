"""Where a demo-car wing's lift comes from, element by element, and where its suction side separates (diagnostic).

Reads a finished csm OpenFOAM case of the demo car (ASCII polyMesh, the latest reconstructed time), takes each
face of one wing patch back into the design frame (the part's pose matrix from the manifest) and then the floor
frame (the ride-height line from the manifest's ride heights), gives it to the nearest element section of
:data:`cfdsetup.democar.FRONT_WING` / ``REAR_WING``, and prints:

- each element's pressure CLA, its suction side's share, and the area fraction of its suction side where the
  near-wall flow (the velocity of the face's owner cell, relative to the car) runs forward along the chord
  (reversed: separated or recirculating);
- per element, the suction side along the chord (``--chord-bins``): area-weighted Cp, the near-wall velocity
  along the chord over V, the reversed fraction;
- along the span (``--span-bin-m``): every element's CLA and the main element's reversed fraction.

    python benchmarks/wing_split.py runs/s20/medium --patch rear_wing

SRF turns (``Urel`` is the velocity relative to the car) and straight cases (``U``) only: an MRF case's ``U`` is
absolute outside the car's zone, and a user's own CAD has no element sections to split by. Pressure part only,
as ``body_split.py``: its total is printed beside the patch's logged pressure lift (they must agree).
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np
from body_split import logged_pressure_force, read_patch_pressure

from cfdsetup import democar
from cfdsetup.foamio import read_internal_vectors
from cfdsetup.wingsections import WingDesign, wing_sections

WINGS = {"front_wing": "FRONT_WING", "rear_wing": "REAR_WING"}
#: a face is on an element's suction (lower) side when its inward normal has this much along the element's
#: upward chord normal (0.3: the leading-edge nose and the blunt trailing edge count as neither side)
SUCTION_NORMAL = 0.3


def floor_frame(cf_lab: np.ndarray, man: dict, patch: str) -> np.ndarray:
    """Face centres (lab) to the floor frame of the demo car's design: (x from the front axle, y left, z above the
    ride-height line)."""
    m = np.asarray(man["parts"][patch]["matrix"], dtype=float)
    d = (cf_lab - m[:3, 3]) @ m[:3, :3]  # the inverse of a rigid pose: R^T (p - t)
    hf, hr = (float(man["ride_height_m"][k]) for k in ("front", "rear"))
    d[:, 2] -= democar.floor_z(d[:, 0], float(man["vehicle"]["wheelbase_m"]), hf, hr)
    return d


def chord_frame(el_incidence_deg: float) -> tuple[np.ndarray, np.ndarray]:
    """(rearward along the chord, upward chord normal) in the (x, z) floor plane of an element at that incidence."""
    a = math.radians(el_incidence_deg)
    return np.array([-math.cos(a), math.sin(a)]), np.array([math.sin(a), math.cos(a)])


def assign_elements(xz: np.ndarray, secs: list[np.ndarray]) -> np.ndarray:
    """Index of the nearest element outline for each (x, z) point."""
    d = []
    for s in secs:
        a, b = s, np.roll(s, -1, axis=0)
        ab = b - a
        t = np.clip(((xz[:, None, :] - a[None]) * ab[None]).sum(-1) / (ab * ab).sum(-1)[None], 0.0, 1.0)
        d.append(np.linalg.norm(xz[:, None, :] - (a[None] + t[..., None] * ab[None]), axis=-1).min(axis=1))
    return np.argmin(np.stack(d, axis=1), axis=1)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("case", type=Path, help="csm case directory of the demo car (manifest.json and openfoam/)")
    ap.add_argument("--patch", choices=tuple(WINGS), default="rear_wing")
    ap.add_argument("--chord-bins", type=int, default=10)
    ap.add_argument("--span-bin-m", type=float, default=0.1)
    ap.add_argument("--chord-half-span-m", type=float, default=None,
                    help="the chordwise tables take faces within this of the centre plane (default: all inside "
                         "the endplates)")
    a = ap.parse_args(argv)
    man = json.loads((a.case / "manifest.json").read_text())
    wing: WingDesign = getattr(democar, WINGS[a.patch])
    foam = a.case / "openfoam"
    t, sf, cf, owner, p = read_patch_pressure(foam, a.patch)
    n = len(p)
    u_name = "Urel" if (t / "Urel").is_file() else "U"
    if u_name == "U" and not man.get("straight", False):
        raise SystemExit(f"{t}: no Urel: an MRF turn's U is not relative to the car (SRF turns and straight cases only)")
    rot = np.asarray(man["parts"][a.patch]["matrix"], dtype=float)[:3, :3]
    u = read_internal_vectors(t / u_name)[owner] @ rot  # near-wall velocity, design axes
    nh = (sf / np.linalg.norm(sf, axis=1)[:, None]) @ rot  # into the part, design axes
    rho = float(man["reference"]["air_density_kg_m3"])
    q = float(man["reference"]["dynamic_pressure_pa"])
    speed = math.sqrt(2.0 * q / rho)
    cla = -rho * p * sf[:, 2] / q  # sf points out of the fluid (into the part): the force on the part
    area = np.linalg.norm(sf, axis=1)
    ff = floor_frame(cf, man, a.patch)
    xz = ff[:, [0, 2]]
    secs = wing_sections(wing)
    el = assign_elements(xz, secs)
    between = np.abs(ff[:, 1]) < wing.endplate_y_m - 0.002  # the elements between the endplates' inner faces
    print(f"{a.case} patch {a.patch} at time {t.name}: {n} faces, pressure CLA {cla.sum():+.3f} m^2 "
          f"(endplates and tips {cla[~between].sum():+.3f})")
    logged = logged_pressure_force(foam, a.patch, t.name)
    if logged is not None:
        print(f"  (forces_{a.patch} logged pressure CLA {-logged[2] / q:+.3f} m^2 at {t.name}: the sums must agree)")
    half = a.chord_half_span_m if a.chord_half_span_m is not None else wing.endplate_y_m
    suction = np.zeros(n, dtype=bool)
    ut = np.zeros(n)
    for i, e in enumerate(wing.elements):
        along, up = chord_frame(e.incidence_deg)
        mine = el == i
        suction |= mine & (nh[:, [0, 2]] @ up > SUCTION_NORMAL)
        ut[mine] = u[mine][:, [0, 2]] @ along
    rev = ut < 0.0
    for i, (e, s) in enumerate(zip(wing.elements, secs, strict=True)):
        along, _ = chord_frame(e.incidence_deg)
        m = between & (el == i)
        ms = m & suction
        frac = area[ms & rev].sum() / max(area[ms].sum(), 1e-300)
        print(f"  element {i} (NACA {e.naca}, {e.chord_m:.2f} m, {e.incidence_deg:g} deg): CLA {cla[m].sum():+.3f}, "
              f"suction side {cla[ms].sum():+.3f}, reversed near-wall flow on {100 * frac:.0f} % of it")
        le = s[np.argmax(s[:, 0])]
        xi = ((xz - le) @ along) / e.chord_m
        for k in range(a.chord_bins):
            lo, hi = k / a.chord_bins, (k + 1) / a.chord_bins
            mm = ms & (np.abs(ff[:, 1]) < half) & (xi >= lo) & ((xi < hi) | (k == a.chord_bins - 1))
            if mm.any():
                w = area[mm]
                print(f"    x/c {lo:.2f}-{hi:.2f}: Cp {np.sum(p[mm] * w) / w.sum() * rho / q:+.2f}, "
                      f"u_chord/V {np.sum(ut[mm] * w) / w.sum() / speed:+.2f}, reversed {100 * w[rev[mm]].sum() / w.sum():3.0f} %")
    print(f"  along the span (y left, bins of {a.span_bin_m} m): CLA per element; main element's suction side reversed")
    edges = np.arange(math.floor(-wing.endplate_y_m / a.span_bin_m), math.ceil(wing.endplate_y_m / a.span_bin_m) + 1)
    for lo in edges[:-1] * a.span_bin_m:
        mb = between & (ff[:, 1] >= lo) & (ff[:, 1] < lo + a.span_bin_m)
        if not mb.any():
            continue
        per = " ".join(f"{cla[mb & (el == i)].sum():+.3f}" for i in range(len(wing.elements)))
        m0 = mb & (el == 0) & suction
        frac = area[m0 & rev].sum() / max(area[m0].sum(), 1e-300)
        print(f"    y {lo:+.2f}..{lo + a.span_bin_m:+.2f} m: {per}   main reversed {100 * frac:3.0f} %")


if __name__ == "__main__":
    main()
