"""``csm sweep``, ``csm run`` and ``csm collect``: build, run and collect an aeromap sweep."""

from __future__ import annotations

import argparse
import collections
from collections.abc import Sequence
from pathlib import Path

from vehdyn.cli import run_guarded, setup_logging


def _mib(n: float) -> str:
    return f"{n / 2**20:.2f} MiB"


def sweep_main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="csm sweep", description="Build an aeromap sweep of cornering CFD cases from a sweep "
                                "spec (base case + grid, CSV table or Latin hypercube). Re-running changes only what "
                                "changed; an interrupted build completes when re-run.")
    p.add_argument("spec", help="sweep YAML (e.g. cases/aeromap_paper.yaml)")
    p.add_argument("-o", "--output", required=True, help="sweep folder (created; re-used on re-runs)")
    p.add_argument("--jobs", type=int, default=1, help="worker processes writing cases (default 1)")
    p.add_argument("--force", action="store_true", help="rebuild every point, even unchanged ones")
    p.add_argument("--prune", action="store_true", help="delete case folders no longer in the spec (only those csm wrote "
                   "and that hold no solver results)")
    p.add_argument("--discard-results", action="store_true",
                   help="let rebuilds, --force and --prune delete cases that hold solver results (by default a "
                        "rebuilt case's old folder is kept under DIR/superseded/ and --prune keeps such cases)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--at-converged", action="store_true",
                   help="move every cornering point to the coupled operating point of the base case's vehicle "
                        "(vehicle.aero.map + suspension compliance): converged ride heights, roll and sideslip; "
                        "writes DIR/converged.csv (second CFD round where the car actually is)")
    p.add_argument("-v", "--verbose", action="store_true")
    a = p.parse_args(argv)
    setup_logging(a.verbose)

    def go() -> int:
        from .sweep import at_converged, build_sweep, load_sweep, write_converged_csv

        spec = load_sweep(a.spec)
        if a.at_converged:
            n0 = len(spec.points)
            spec, conv = at_converged(spec)
            path = write_converged_csv(a.output, conv)
            print(f"csm sweep: --at-converged: {n0} point(s) -> {len(spec.points)} coupled operating point(s) "
                  f"({path})")
            for r in conv:
                if r["status"] == "converged":
                    print(f"  {r['name']}: ride height {r['ride_height_front_m'] * 1e3:.3f} / "
                          f"{r['ride_height_rear_m'] * 1e3:.3f} mm, roll {r['roll_deg']:.4f} deg, sideslip "
                          f"{r['sideslip_deg']:.4f} deg ({r['iterations']} iterations; from {r['from_points']})")
        rep = build_sweep(spec, Path(a.output), jobs=a.jobs, force=a.force, prune=a.prune,
                          discard_results=a.discard_results,
                          progress=False if a.no_progress else None)
        reasons = collections.Counter(r["reason_code"] for r in rep.rows if r.get("status") == "skipped")
        n_corner = sum(r["kind"] == "corner" for r in rep.rows)
        print(f"csm sweep: {spec.name}: {len(spec.points)} point(s) ({spec.mode}), {rep.n_cases} case(s) in "
              f"{rep.out_dir} ({len(rep.built)} written, {len(rep.unchanged)} unchanged; "
              f"{len(rep.rows) - n_corner} straight-line reference(s)) in {rep.seconds:.1f} s")
        if reasons:
            print("  skipped: " + ", ".join(f"{n} {k}" for k, n in sorted(reasons.items())) + "  (reasons in sweep.csv)")
        if rep.n_cases:
            print(f"  disk: {_mib(rep.cases_bytes / rep.n_cases)} per case + shared geometry {_mib(rep.store_bytes)} "
                  f"= {_mib(rep.total_bytes)} total ({_mib(rep.apparent_bytes)} without sharing)")
            print(f"  next: csm run {a.output} --jobs N   or on a cluster: {Path(a.output) / 'submit_slurm.sh'}")
        if rep.kept_results:
            print(f"  {len(rep.kept_results)} rebuilt case(s) held solver results: old folders kept in "
                  + ", ".join(rep.kept_results[:3]) + (" ..." if len(rep.kept_results) > 3 else ""))
        left = len(rep.stale) - len(rep.pruned)
        if rep.pruned:
            print(f"  pruned {len(rep.pruned)} old case folder(s)")
        if left:
            print(f"  {left} old case folder(s) are not in this spec (kept; --prune deletes those csm wrote "
                  "without results)")
        return 0

    return run_guarded(go)


def run_main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="csm run", description="Run the OpenFOAM cases of a sweep on this machine: a pool "
                                "of N cases at a time, each optionally MPI-parallel; done cases are skipped; "
                                "failures are marked and the rest go on.")
    p.add_argument("sweep_dir", help="sweep folder written by csm sweep")
    p.add_argument("--jobs", type=int, default=1, help="cases at the same time (default 1)")
    p.add_argument("--np", type=int, default=1, help="MPI processes per case (default 1)")
    p.add_argument("--timeout-s", type=float, help="wall-clock limit per case [s]")
    p.add_argument("--case", action="append", help="run only this case (repeatable)")
    p.add_argument("--continue", dest="resume", action="store_true",
                   help="cases stopped mid-solve (timeout, Ctrl-C) carry on from their latest iteration "
                        "(Allrun NP continue) instead of being refused")
    p.add_argument("--end", type=int, help="with --continue: the iteration to carry them on to (default: their endTime)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("-v", "--verbose", action="store_true")
    a = p.parse_args(argv)
    setup_logging(a.verbose)

    def go() -> int:
        from .run import check_end_iteration
        from .sweep import run_sweep

        check_end_iteration(a.end, a.resume)  # before any case runs (run_case's own check marks one case failed)
        rows = run_sweep(Path(a.sweep_dir), jobs=a.jobs, n_procs=a.np, timeout_s=a.timeout_s, names=a.case,
                         progress=False if a.no_progress else None, resume=a.resume, end_iteration=a.end)
        c = collections.Counter(r["status"] for r in rows)
        print(f"csm run: {len(rows)} case(s): " + ", ".join(f"{n} {k}" for k, n in sorted(c.items())))
        for r in rows:
            if r["status"] not in ("done", "skipped_done"):
                print(f"  {r['name']}: {r['status']} (log: {r.get('log') or r.get('error', '')})")
        return 0 if all(r["status"] in ("done", "skipped_done") for r in rows) else 1

    return run_guarded(go)


def collect_main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="csm collect", description="Collect a sweep's force coefficients (tail means, "
                                "convergence flags) into DIR/aeromap.csv and plots under DIR/plots.")
    p.add_argument("sweep_dir", help="sweep folder")
    p.add_argument("--tail-fraction", type=float, default=0.2, help="share of the iterations averaged (default 0.2)")
    p.add_argument("--no-plots", action="store_true", help="only aeromap.csv")
    p.add_argument("-v", "--verbose", action="store_true")
    a = p.parse_args(argv)
    setup_logging(a.verbose)

    def go() -> int:
        from .collect import collect

        rep = collect(Path(a.sweep_dir), tail_fraction=a.tail_fraction, plots=not a.no_plots)
        n = len(rep.aeromap)
        print(f"csm collect: {n} case(s) -> {rep.csv_path} ({len(rep.not_converged)} not converged, "
              f"{len(rep.missing)} without results)")
        for pth in rep.plots:
            print(f"  plot: {pth}")
        return 0 if n else 1

    return run_guarded(go)
