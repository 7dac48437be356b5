"""``csm case``: write (and optionally run) a cornering CFD case from a case YAML."""

from __future__ import annotations

import argparse
import json
import logging
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from vehdyn.cli import run_guarded, setup_logging

log = logging.getLogger("cfdsetup")


def apply_overrides(raw: dict[str, Any], *, radius_m: float | None = None, speed_m_s: float | None = None,
                    lateral_accel_g: float | None = None, direction: str | None = None,
                    ride_height_front_m: float | None = None, ride_height_rear_m: float | None = None,
                    repair: bool = False) -> None:
    """Put ``csm case`` overrides into the raw case mapping (validated with it by the schema afterwards)."""
    op = dict(raw.get("operating_point") or {})
    if radius_m is not None:
        op["radius_m"] = radius_m
    if speed_m_s is not None:
        op.pop("lateral_accel_g", None)
        op["speed_m_s"] = speed_m_s
    if lateral_accel_g is not None:
        op.pop("speed_m_s", None)
        op["lateral_accel_g"] = lateral_accel_g
    if direction is not None:
        op["direction"] = direction
    raw["operating_point"] = op
    geo = dict(raw.get("geometry") or {})
    if ride_height_front_m is not None:
        geo["ride_height_front_m"] = ride_height_front_m
    if ride_height_rear_m is not None:
        geo["ride_height_rear_m"] = ride_height_rear_m
    if repair:
        geo["repair"] = True
    if geo or "geometry" in raw:
        raw["geometry"] = geo


def case_main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="csm case", description="Write a cornering CFD case (OpenFOAM and/or STAR-CCM+) "
                                "from a case YAML: operating point solved by vehdyn, car posed, donut domain, "
                                "refinement, solver input, manifest and previews.")
    p.add_argument("case", help="case YAML (e.g. cases/skidpad.yaml)")
    p.add_argument("-o", "--output", required=True, help="case folder to write (must not exist unless --force)")
    p.add_argument("--force", action="store_true", help="replace an existing case folder")
    p.add_argument("--preset", choices=("coarse", "medium", "default", "fine"), help="override mesh.preset")
    p.add_argument("--solver", action="append", choices=("openfoam", "starccm"), help="override solvers (repeatable)")
    p.add_argument("--formulation", choices=("srf", "mrf"), help="override openfoam.formulation")
    p.add_argument("--iterations", type=int, help="override openfoam.iterations (>= 1)")
    p.add_argument("--radius-m", type=float, help="override operating_point.radius_m [m]")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--speed-m-s", type=float, help="override: drive by speed [m/s] (replaces lateral_accel_g)")
    g.add_argument("--lateral-accel-g", type=float, help="override: drive by lateral acceleration [G] (replaces speed_m_s)")
    p.add_argument("--direction", choices=("left", "right"), help="override operating_point.direction")
    p.add_argument("--ride-height-front-m", type=float, help="override geometry.ride_height_front_m [m]")
    p.add_argument("--ride-height-rear-m", type=float, help="override geometry.ride_height_rear_m [m]")
    p.add_argument("--repair", action="store_true", help="repair open or inconsistently oriented CAD parts "
                   "(geometry.repair: true); what was changed is listed in manifest.json and summary.txt")
    p.add_argument("--straight", action="store_true", help="write the straight-line case (same car, same reference)")
    p.add_argument("--pose-as-turn", action="store_true", help="with --straight (implied): the straight case posed as "
                   "its turn (the turn's roll, steer and sideslip; straight_pose: turn)")
    p.add_argument("--no-preview", action="store_true", help="skip the preview PNGs")
    p.add_argument("--run", action="store_true", help="run the OpenFOAM case after writing it (./Allrun)")
    p.add_argument("--np", type=int, default=1, help="MPI processes for --run")
    p.add_argument("-v", "--verbose", action="store_true")
    a = p.parse_args(argv)
    setup_logging(a.verbose)

    def go() -> int:
        from vehdyn.config import load_yaml

        from .case import prepare_case, write_case
        from .config import CaseConfig

        src = Path(a.case)
        raw = load_yaml(src)
        if a.preset:
            raw["mesh"] = dict(raw.get("mesh") or {}, preset=a.preset)
        if a.solver:
            raw["solvers"] = a.solver
        if a.formulation or a.iterations is not None:
            of = dict(raw.get("openfoam") or {})
            if a.formulation:
                of["formulation"] = a.formulation
            if a.iterations is not None:  # 0 or negative: refused by the schema, naming openfoam.iterations
                of["iterations"] = a.iterations
                # a YAML write_interval stays (clamped to the iterations by the case); without one the schema's
                # default applies (<= 100 and < iterations: intermediate fields). Setting it to the iterations,
                # as csm did until session 5, left a --iterations run without intermediate writes
            raw["openfoam"] = of
        if a.straight or a.pose_as_turn:
            raw["straight"] = True
        if a.pose_as_turn:
            raw["straight_pose"] = "turn"
        apply_overrides(raw, radius_m=a.radius_m, speed_m_s=a.speed_m_s, lateral_accel_g=a.lateral_accel_g,
                        direction=a.direction, ride_height_front_m=a.ride_height_front_m,
                        ride_height_rear_m=a.ride_height_rear_m, repair=a.repair)
        t0 = time.perf_counter()
        cfg = CaseConfig.from_mapping(raw, src.parent.resolve(), source=src.resolve())
        ctx = prepare_case(cfg)
        out = write_case(ctx, Path(a.output), force=a.force, previews=not a.no_preview)
        dt = time.perf_counter() - t0
        kind = ("straight-line" + (", posed as its turn" if ctx.posed_state is not None else "") if cfg.straight
                else f"{cfg.operating_point.direction} turn R = {ctx.radius_m:g} m")
        print(f"csm case: wrote {out} ({kind}, V = {ctx.speed_m_s:.3f} m/s, {', '.join(cfg.solvers)}, "
              f"mesh preset {cfg.mesh.preset}) in {dt:.2f} s")
        if ctx.steady is not None:
            d = ctx.steady.to_dict()
            print(f"  steer inner/outer {d['steer_inner_deg']:.3f}/{d['steer_outer_deg']:.3f} deg, sideslip "
                  f"{d['sideslip_deg']:.4f} deg, roll {d['roll_deg']:.4f} deg, Omega {ctx.omega_z_rad_s:.5f} rad/s")
        if ctx.cad is not None and ctx.cad.frame_source != "demo":
            cg = ctx.cad
            print(f"  CAD frame {cg.frame_source}: forward {cg.forward}, origin_m {[round(x, 4) for x in cg.origin_m]}; "
                  f"design ride height {1000 * cg.design_ride_height_m[0]:.1f}/{1000 * cg.design_ride_height_m[1]:.1f} mm "
                  f"({'/'.join(cg.design_ride_height_source)})")
            for r in cg.repairs:
                for act in r.actions:
                    print(f"  repaired {r.part}: {act}")
        if ctx.clearances:
            print("  ground clearance: " + ", ".join(f"{c.part} {1000 * c.clearance_m:.1f} mm" + (" (!)" if c.warning else "")
                                                    for c in ctx.clearances if not c.role.startswith("wheel"))
                  + "; (!) = fewer than 4 cells across the gap (see summary.txt)")
        if "openfoam" in cfg.solvers:
            print(f"  run it: (cd {out / 'openfoam'} && ./Allrun [NP])")
        if a.run:
            from .results import summarize
            from .run import run_case

            res = run_case(out / "openfoam", n_procs=a.np)
            print(f"csm case: OpenFOAM run {res['status']} in {res['seconds']:.1f} s (log: {res['log']})")
            if res["status"] != "done":
                return 1
            sm = summarize(out / "openfoam")
            print(json.dumps({k: sm[k] for k in ("cla_m2", "cda_m2", "side_area_m2", "balance_front", "yaw_moment_nm",
                                                 "converged")}, indent=2))
        return 0

    return run_guarded(go)


#: coefficients printed by ``csm results`` (path axes, q = 1/2 rho (Omega R)^2)
RESULT_COLUMNS = (("cla_m2", "CLA m2"), ("cda_m2", "CDA m2"), ("side_area_m2", "CSA m2"), ("downforce_n", "Down N"),
                  ("drag_n", "Drag N"), ("side_force_n", "Side N"), ("yaw_moment_nm", "Yaw Nm"))


def case_results(case_dir: Path) -> dict[str, Any]:
    """One case's results: the whole car (with the convergence verdict of results.summarize) and each part.

    Parameters
    ----------
    case_dir : the case folder written by ``csm case`` or its ``openfoam/`` subfolder

    Notes
    -----
    Each part's coefficients are the mean over the same converged tail as the whole car's, from the
    case's ``forces_<part>`` function object, resolved in the same path axes (results.coefficients).
    """
    import numpy as np

    from vehdyn.errors import DataError

    from .results import coefficients, read_forces, summarize

    d = Path(case_dir)
    of = d / "openfoam" if (d / "openfoam").is_dir() else d
    mp = of.parent / "manifest.json" if (of.parent / "manifest.json").is_file() else of / "manifest.json"
    if not mp.is_file():
        raise DataError(f"{case_dir}: no manifest.json (give a case folder written by csm case, or its openfoam/)")
    man = json.loads(mp.read_text(encoding="utf-8"))
    total = summarize(of)
    k = int(total["tail_iterations"])
    parts: dict[str, dict[str, float]] = {}
    for name in man.get("parts", {}):
        try:
            co = coefficients(read_forces(of, f"forces_{name}"), man)
        except DataError:
            continue  # a case from before per-part forces: the whole car only
        parts[name] = {key: float(np.nanmean(co[key][-k:])) for key, _ in RESULT_COLUMNS}
    from .cooling import radiator_results

    cooling = radiator_results(of, man, tail_fraction=k / max(1, int(total["iterations"]))) if man.get("radiators") else []
    return {"case": man.get("case"), "folder": str(of), "total": total, "parts": parts, "radiators": cooling,
            "tangent": man["reference"]["path_tangent"]}


def results_main(argv: Sequence[str] | None = None) -> int:
    """``csm results CASE_DIR [--json]``: coefficients in path axes, per part, with the convergence verdict."""
    p = argparse.ArgumentParser(prog="csm results", description="Read one case's OpenFOAM forces: coefficients in "
                                "path axes (drag opposite the path tangent, side force toward the turn centre, "
                                "downforce positive) for the whole car and each part, with the convergence verdict.")
    p.add_argument("case_dir", help="case folder written by csm case (or its openfoam/ subfolder)")
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    p.add_argument("-v", "--verbose", action="store_true")
    a = p.parse_args(argv)
    setup_logging(a.verbose)

    def go() -> int:
        import numpy as np

        res = case_results(Path(a.case_dir))
        if a.json:
            print(json.dumps(res, indent=2, sort_keys=True, default=float))
            return 0
        t = res["total"]
        verdict = "DIVERGED" if t["diverged"] else ("converged" if t["converged"] else (
            "NOT converged (statistically steady)" if t.get("statistically_steady") else "NOT converged"))
        kind = "straight line" if t["straight"] else f"R = {t['radius_m']:g} m"
        print(f"csm results: {res['case']} ({kind}, V = {t['speed_m_s']:.3f} m/s): {verdict} after {t['iterations']} "
              f"iterations (means over the last {t['tail_iterations']})")
        print(f"  {'part':<16}" + "".join(f"{h:>11}" for _, h in RESULT_COLUMNS))
        rows = [("car", t)] + list(res["parts"].items())
        for name, r in rows:
            print(f"  {name:<16}" + "".join(f"{r[k]:>11.4g}" for k, _ in RESULT_COLUMNS))
        print(f"  aero balance (front share of downforce) {t['balance_front']:.4f}, CL {t['cl']:.4f}, CD {t['cd']:.4f}")
        print("  iteration uncertainty of the means: " + ", ".join(
            f"{lab} ±{t[k + '_unc']:.3g}" for k, lab in (("cla_m2", "CLA"), ("cda_m2", "CDA"), ("side_area_m2", "CSA"),
                                                        ("balance_front", "balance")) if k + "_unc" in t))
        if not t["converged"]:
            print(f"  verdict: {t['verdict']}")
            if not t["diverged"]:
                more = ("the tail mean is usable; more iterations narrow its uncertainty"
                        if t.get("statistically_steady") else "more iterations may settle it")
                print(f"  {more}: (cd {res['folder']} && ./Allrun NP continue {t['iterations'] + 500})")
        if t.get("layer_coverage_pct") is not None or t.get("checkmesh_ok") is not None:
            cov = t.get("layer_coverage_pct")
            print(f"  mesh: prism layers on {'?' if cov is None else format(cov, '.1f')} % of the wall faces, checkMesh "
                  f"{'OK' if t.get('checkmesh_ok') else 'FAILED'}"
                  + (f", layer quality {t['layer_quality']}" if t.get("layer_quality") else ""))
        if t.get("yplus_average"):
            bare = set(t.get("unlayered_parts", ()))
            print("  y+ average (target 40, wall-function band 30-100): "
                  + ", ".join(f"{n} {v:.0f}" + (" (no layers)" if n in bare else "") for n, v in t["yplus_average"].items()))
        if res["radiators"]:
            print("  radiators (mean core velocity front to back; dp and force: Darcy-Forchheimer at that velocity; the "
                  "car's wall forces above exclude them)")
            print(f"  {'radiator':<16}{'V m/s':>9}{'Q m3/s':>10}{'mdot kg/s':>11}{'dp Pa':>9}{'F_drag N':>10}")
            tang = np.asarray(res["tangent"], dtype=float)
            for r in res["radiators"]:
                drag = -float(np.dot(r["force_n"], tang))
                print(f"  {r['name']:<16}{r['mean_velocity_m_s']:>9.3f}{r['volume_flow_m3_s']:>10.4f}"
                      f"{r['mass_flow_kg_s']:>11.4f}{r['pressure_drop_pa']:>9.2f}{drag:>10.3f}")
        return 0

    return run_guarded(go)
