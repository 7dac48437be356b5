"""The flow in the ground gap under a car: a plan-view map and an along-car table (diagnostic).

Reads a finished csm OpenFOAM case (ASCII cell centres ``0/C`` and ``Urel``/``p`` at the latest reconstructed
time, or ``--time``) and takes the cells whose centres lie ``--z-band`` above the ground (z = 0). In the car's
frame (s from the front axle, + forward; y + left, from the manifest's wheel centres, so a turn and a straight
case read alike) it prints, per 0.1 m of s, the mean rearward relative speed over the reference speed (u/V:
1 is the free stream, below 0 the gap flows forward) and the mean Cp, over the floor's width and per side, and
writes a plan-view map of both (``--png``).

    python benchmarks/gap_flow.py runs/s15/medium --png gap_medium.png
    python benchmarks/gap_flow.py runs/s15/default --time 600 --z-band 0.003 0.030
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from cfdsetup.foamio import car_axes, latest_time, read_internal_scalars, read_internal_vectors


def gap_table(case: Path, time: str | None = None, z_band: tuple[float, float] = (0.003, 0.030),
              half_width_m: float = 0.55, bin_m: float = 0.1) -> tuple[dict[str, np.ndarray], list[dict[str, float]], str]:
    """The gap cells {s, y, u_v, cp}, the along-car rows [{s_lo, n, u_v, u_v_min, cp, u_v_left, u_v_right}] and
    the time folder read."""
    man = json.loads((case / "manifest.json").read_text())
    foam = case / "openfoam"
    t = foam / time if time else latest_time(foam)
    c = read_internal_vectors(foam / "0" / "C")
    u = read_internal_vectors(t / "Urel")
    p = read_internal_scalars(t / "p")
    n = len(c)
    u = np.broadcast_to(u, (n, 3))
    p = np.broadcast_to(p, (n,))
    rho = float(man["reference"]["air_density_kg_m3"])
    q = float(man["reference"]["dynamic_pressure_pa"])
    v_ref = (2.0 * q / rho) ** 0.5
    front, ex, ey = car_axes(man)
    m = (c[:, 2] > z_band[0]) & (c[:, 2] < z_band[1])
    cells = {"s": (c[m] - front) @ ex, "y": (c[m] - front) @ ey, "u_v": -(u[m] @ ex) / v_ref, "cp": p[m] * rho / q}
    rows = []
    s, y = cells["s"], cells["y"]
    for lo in np.arange(np.floor(s.min() / bin_m), np.floor(s.max() / bin_m) + 1) * bin_m if s.size else []:
        k = (s >= lo) & (s < lo + bin_m) & (np.abs(y) < half_width_m)
        if k.any():
            left, right = k & (y > 0.0), k & (y < 0.0)
            rows.append({"s_lo": float(lo), "n": int(k.sum()), "u_v": float(cells["u_v"][k].mean()),
                         "u_v_min": float(cells["u_v"][k].min()), "cp": float(cells["cp"][k].mean()),
                         "u_v_left": float(cells["u_v"][left].mean()) if left.any() else float("nan"),
                         "u_v_right": float(cells["u_v"][right].mean()) if right.any() else float("nan")})
    return cells, rows, t.name


def plot(cells: dict[str, np.ndarray], title: str, png: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(2, 1, figsize=(11, 8), sharex=True)
    for a, key, label, lim, cmap in ((ax[0], "u_v", "rearward Urel / V", (-0.5, 1.5), "viridis"),
                                     (ax[1], "cp", "Cp", (-1.5, 1.0), "RdBu_r")):
        sc = a.scatter(cells["s"], cells["y"], c=cells[key], s=3, cmap=cmap, vmin=lim[0], vmax=lim[1])
        fig.colorbar(sc, ax=a, label=label)
        a.set_aspect("equal")
        a.set_ylabel("y [m] (+ left)")
        a.grid(alpha=0.3)
    ax[1].set_xlabel("s from the front axle [m] (+ forward)")
    ax[0].set_title(title)
    fig.tight_layout()
    fig.savefig(png, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("case", type=Path, help="csm case directory (holds manifest.json and openfoam/)")
    ap.add_argument("--time", help="time folder (default: the latest)")
    ap.add_argument("--z-band", type=float, nargs=2, default=(0.003, 0.030), metavar=("LO", "HI"),
                    help="cell centres this high above the ground [m]")
    ap.add_argument("--half-width-m", type=float, default=0.55, help="the table's floor half width [m]")
    ap.add_argument("--s-range", type=float, nargs=2, default=(-2.2, 0.5), metavar=("LO", "HI"),
                    help="the map's and table's along-car range [m]")
    ap.add_argument("--png", type=Path, help="write the plan-view map here")
    a = ap.parse_args(argv)
    cells, rows, time = gap_table(a.case, a.time, tuple(a.z_band), a.half_width_m)
    keep = (cells["s"] >= a.s_range[0]) & (cells["s"] <= a.s_range[1]) & (np.abs(cells["y"]) < 0.8)
    cells = {k: v[keep] for k, v in cells.items()}
    print(f"{a.case}: {keep.sum()} cells {a.z_band[0] * 1000:.0f}-{a.z_band[1] * 1000:.0f} mm above the ground; "
          f"|y| < {a.half_width_m} m in the table")
    print("  s from        cells   u/V  (min)     Cp   u/V left  right")
    for r in rows:
        if a.s_range[0] <= r["s_lo"] <= a.s_range[1]:
            print(f"  {r['s_lo']:+.2f} m  {r['n']:9d} {r['u_v']:+.2f} ({r['u_v_min']:+.2f}) {r['cp']:+.3f}"
                  f"   {r['u_v_left']:+.2f}   {r['u_v_right']:+.2f}")
    if a.png:
        plot(cells, f"{a.case.name} at {time}: "
                    f"cells {a.z_band[0] * 1000:.0f}-{a.z_band[1] * 1000:.0f} mm above the ground", a.png)
        print(f"  map: {a.png}")


if __name__ == "__main__":
    main()
