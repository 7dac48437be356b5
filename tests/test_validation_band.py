"""The validation driver's uncertainty arithmetic: noise bands of a difference and Celik's GCI (no solver)."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from cfdsetup.validation import compare, gci, write_report


def _case(cla: float, cda: float, unc: float = 0.0, cells: int = 1000) -> dict:
    return {"status": "done", "cells": cells, "seconds": 1.0, "iterations": 300, "converged": True,
            "cla_m2": cla, "cda_m2": cda, "side_area_m2": 0.01, "balance_front": 0.45, "yaw_moment_nm": 0.0,
            **{f"{k}_unc": unc for k in ("cla_m2", "cda_m2", "side_area_m2", "balance_front")}}


def test_gci_recovers_a_manufactured_order_and_limit() -> None:
    # phi(h) = 2 + 0.5 h^2 on h = N^(-1/3) for N = 8000, 1000, 125 (refinement ratio 2): exact p = 2,
    # phi_ext = 2; GCI_fine = 1.25 |phi1 - phi2| / |phi1| / (2^2 - 1)
    cells = [8000, 1000, 125]
    phi = [2.0 + 0.5 * n ** (-2.0 / 3.0) for n in cells]
    g = gci(phi, cells)
    assert g is not None
    assert g["p"] == pytest.approx(2.0, rel=1e-9)
    assert g["phi_ext"] == pytest.approx(2.0, rel=1e-12)
    assert g["gci_fine"] == pytest.approx(1.25 * abs(phi[0] - phi[1]) / phi[0] / 3.0, rel=1e-9)
    # non-uniform ratios (1.5, 1.33): still exact for a pure power law, through the fixed point in q(p)
    cells2 = [27000, 8000, 3375]
    g2 = gci([2.0 + 0.5 * n ** (-0.5) for n in cells2], cells2)  # h^1.5
    assert g2 is not None and g2["p"] == pytest.approx(1.5, rel=1e-8)
    # oscillating convergence: no GCI
    assert gci([1.0, 1.1, 1.05], cells) is None
    # monotone but far from the asymptotic range: the demo car's skidpad side area on default, medium, coarse
    # (0.0004, -0.0567, -0.0582 m2) once gave p ~ 90 and a GCI of 0.00 %; its change grows 38-fold with
    # refinement, so it is diverging: no order, no extrapolation
    far = gci([0.0004, -0.0567, -0.0582], [757_102, 395_342, 121_586])
    assert far is not None and far["in_range"] is False and far["divergent"] and "gci_fine" not in far
    # converging faster than any scheme's order (phi = 2 + 0.5 h^6): p = 6 is outside 0.5-4, no GCI either
    fast = gci([2.0 + 0.5 * n ** (-2.0) for n in cells], cells)
    assert fast is not None and fast["p"] == pytest.approx(6.0, rel=1e-9) and fast["in_range"] is False
    assert "divergent" not in fast and "gci_fine" not in fast
    assert g["in_range"] and g2["in_range"]
    # monotone but diverging: the change doubles at each refinement (phi 1.125, 1.25, 1.5 from coarse to fine);
    # Celik's |ln| made this p = 1 with a 21 % GCI and an extrapolation to 1.75, further from the data
    div = gci([1.5, 1.25, 1.125], [8000, 1000, 125])
    assert div is not None and div["divergent"] is True and div["in_range"] is False and "gci_fine" not in div
    assert div["p"] == pytest.approx(-1.0, rel=1e-12)
    # session 9's demo-car body CLA on default, medium, coarse (-0.063, +0.172, +0.249 m2): diverging too
    body = gci([-0.063, 0.172, 0.249], [1_058_116, 483_847, 132_900])
    assert body is not None and body.get("divergent") is True


def test_difference_band_combines_mesh_placement_and_iteration_noise() -> None:
    res = {"a": _case(0.52, 0.44, unc=0.003), "b": _case(0.50, 0.44, unc=0.004),
           "b_shift": _case(0.51, 0.44)}
    c = compare(res, "a", "b", "b")
    d = c["cla_m2"]
    assert d["delta"] == pytest.approx(0.02) and d["delta_pct"] == pytest.approx(4.0)
    assert d["mesh_noise"] == pytest.approx(0.01)
    assert d["band"] == pytest.approx(math.sqrt(0.01**2 + 0.003**2 + 0.004**2))
    assert d["resolved"]  # 0.02 > 0.0117
    assert not c["cda_m2"]["resolved"]  # no difference at all
    # no shifted twin: iteration part only, mesh noise unknown
    c2 = compare({"a": res["a"], "b": res["b"]}, "a", "b", "b")
    assert math.isnan(c2["cla_m2"]["mesh_noise"]) and c2["cla_m2"]["band"] == pytest.approx(0.005)


def test_placement_means_band_of_two_grid_placements_each_side() -> None:
    # hand numbers: a = 1.22 / 1.17 (a shifted), b = 1.17 / 1.19; means 1.195 and 1.18, delta 0.015 (1.27 %);
    # placement part 0.5 * hypot(0.05, 0.02); iteration part 0.5 * sqrt(4 * 0.01^2) = 0.01
    res = {"a": _case(1.8, 1.22, 0.01), "a_shift": _case(1.7, 1.17, 0.01),
           "b": _case(1.7, 1.17, 0.01), "b_shift": _case(1.72, 1.19, 0.01)}
    c = compare(res, "a", "b", "b", placement_means=True)
    assert c["placement_means"] is True
    d = c["cda_m2"]
    assert d["delta"] == pytest.approx(0.015) and d["delta_pct"] == pytest.approx(100 * 0.015 / 1.18)
    assert d["mesh_noise"] == pytest.approx(0.5 * math.hypot(0.05, 0.02))
    assert d["iteration_unc"] == pytest.approx(0.01)
    assert d["band"] == pytest.approx(math.hypot(0.5 * math.hypot(0.05, 0.02), 0.01))
    assert not d["resolved"]  # 0.015 < 0.029
    # the single comparison of the same numbers: delta 0.05 (4.3 %) against the reference's twin only (0.02)
    s = compare(res, "a", "b", "b")
    assert s["placement_means"] is False and s["cda_m2"]["delta"] == pytest.approx(0.05) and s["cda_m2"]["resolved"]
    # without a's twin (or with a twin that has no results) it falls back to the single comparison
    res.pop("a_shift")
    assert compare(res, "a", "b", "b", placement_means=True)["cda_m2"]["delta"] == pytest.approx(0.05)
    res["a_shift"] = {"status": "failed"}
    assert compare(res, "a", "b", "b", placement_means=True)["placement_means"] is False
    # a twin whose solve diverged is no placement sample (session 18: a posed straight twin at 1.5e5 m2 CLA gave a
    # 2e5 % band): the means fall back to the single comparison, and the single one has no mesh part from it
    res["a_shift"] = _case(1.7, 1.17, 0.01)
    res["b_shift"] = dict(_case(1.5e5, 1.2e4, 3e5), diverged=True)
    assert compare(res, "a", "b", "b", placement_means=True)["placement_means"] is False
    single = compare(res, "a", "b", "b")
    assert math.isnan(single["cda_m2"]["mesh_noise"]) and single["cda_m2"]["band"] == pytest.approx(math.hypot(0.01, 0.01))


def test_report_lists_bands_and_mesh_study(tmp_path) -> None:
    results = {"coarse": {"r250": _case(0.30, 0.41, 0.002, 90_000), "straight20": _case(0.31, 0.40, 0.002, 92_000),
                          "straight20_shift": _case(0.305, 0.40, 0.0, 92_000), "r250_shift": _case(0.29, 0.42, 0.0, 90_000)},
               "medium": {"r250": _case(0.50, 0.43, 0.004, 530_000), "straight20": _case(0.51, 0.43, 0.004, 524_000)}}
    text = write_report(tmp_path, results).read_text()
    assert "R = 250 m vs straight, 20 m/s" in text and "±" in text
    # coarse has both twins: the means of two placements; medium has none: the single comparison
    assert "| coarse | R = 250 m vs straight, 20 m/s (means of two grid placements) |" in text
    assert "| medium | R = 250 m vs straight, 20 m/s |" in text
    assert "Mesh study" in text and "needs 3 levels" in text
    assert (tmp_path / "summary.csv").is_file()
    # a diverged case is no comparison: its row is left out (its case row, with its verdict, stays)
    results["medium"]["straight20"] = dict(results["medium"]["straight20"], diverged=True, cla_m2=1.5e5)
    text = write_report(tmp_path, results).read_text()
    assert "| medium | R = 250 m vs straight, 20 m/s |" not in text and "| medium | straight20 |" in text
    # ... and that row says so, with no coefficient printed (a lost field's 1.5e5 m2 is no result to read)
    row = next(ln for ln in text.splitlines() if ln.startswith("| medium | straight20 |"))
    assert row.endswith("| diverged |") and "150000" not in row and "1.5e" not in row, row


def test_fine_level_is_a_buildable_slurm_sweep(tmp_path) -> None:
    # the mesh study's fine level is written for a cluster: the sweep builds (both pairs, each with its
    # straight twin) at preset fine with SLURM files
    from cfdsetup.sweep import build_sweep, load_sweep
    from vehdyn.resources import cases_dir

    spec = load_sweep(cases_dir() / "validation" / "mesh_study_fine.yaml")
    assert spec.base_raw["mesh"]["preset"] == "fine" and spec.slurm is not None and spec.slurm.ntasks == 32
    rep = build_sweep(spec, tmp_path)
    assert len(rep.built) == 4  # two turns and their straight twins
    assert (tmp_path / "submit_slurm.sh").is_file()


def test_report_only_gathers_the_levels_run_apart_and_runs_nothing(tmp_path, monkeypatch) -> None:
    # the mesh study runs in parts (coarse in CI, medium and default by hand with their own iteration
    # counts); --report-only reports what is there and writes/runs no case
    import json

    from matplotlib.figure import Figure

    import cfdsetup.validation as v

    values = {"coarse": (1.20, 0.95, 120_000), "medium": (1.50, 0.97, 400_000), "default": (1.60, 0.98, 760_000)}
    for preset in values:
        of = tmp_path / preset / "skidpad_srf" / "openfoam"
        of.mkdir(parents=True)
        (of / "csm_status.json").write_text(json.dumps({"status": "done", "seconds": 10.0}))
    (tmp_path / "medium" / "straight11").mkdir()  # never run: no status, left out

    def fake_summarize(case):
        cla, cda, cells = values[case.parent.parent.name]
        return {k: val for k, val in _case(cla, cda, 0.001, cells).items() if k not in ("status", "cells", "seconds")}

    monkeypatch.setattr(v, "summarize", fake_summarize)
    monkeypatch.setattr(v, "_cells", lambda case: values[case.parent.parent.name][2])
    monkeypatch.setattr(v, "history_figure", lambda *a, **k: Figure())
    monkeypatch.setattr(v, "residual_figure", lambda *a, **k: Figure())
    monkeypatch.setattr(v, "build_and_run", lambda *a, **k: pytest.fail("--report-only must not run cases"))
    assert v.main(["-o", str(tmp_path), "--report-only"]) == 0
    text = (tmp_path / "validation.md").read_text()
    assert "| medium | skidpad_srf |" in text and "straight11" not in text
    row = next(ln for ln in text.splitlines() if ln.startswith("| skidpad_srf | cla_m2 |"))
    g = gci([1.60, 1.50, 1.20], [760_000, 400_000, 120_000])
    assert g is not None and f"{100 * g['gci_fine']:.2f} |" in row  # monotone: the GCI is reported
    with pytest.raises(SystemExit, match="no validation cases"):
        v.main(["-o", str(tmp_path / "empty"), "--report-only"])


def test_driver_carries_on_an_interrupted_case_and_refuses_to_rewrite_results(tmp_path, monkeypatch) -> None:
    # a rerun of the driver must not delete a solution: an interrupted case with a written iteration is
    # carried on (Allrun NP continue), a failed one holding results is refused by name, a done one is read
    import json

    import cfdsetup.validation as v
    from vehdyn.errors import ConfigError

    def case(label: str, status: str | None, times: tuple[str, ...] = ()) -> None:
        foam = tmp_path / "coarse" / label / "openfoam"
        foam.mkdir(parents=True)
        (foam / "Allrun").write_text("")
        if status:
            (foam / "csm_status.json").write_text(json.dumps({"status": status, "seconds": 1.0}))
        for t in times:
            (foam / t).mkdir()

    calls: list[tuple[str, bool, int | None]] = []
    monkeypatch.setattr(v, "run_case", lambda d, n_procs, cancel, resume, end_iteration:
                        calls.append((Path(d).parent.name, resume, end_iteration)) or {"status": "done"})
    monkeypatch.setattr(v, "write_case", lambda *a, **k: pytest.fail("a case with results was rewritten"))
    monkeypatch.setattr(v, "_results", lambda cases: {k: {"status": "?"} for k in cases})
    case("r250", "interrupted", ("0", "100", "postProcessing"))
    case("straight20", "done", ("0", "300"))
    assert set(v.build_and_run(tmp_path, "coarse", ["r250", "straight20"], iterations=400)) == {"r250", "straight20"}
    assert calls == [("r250", True, 400)]
    case("skidpad_srf", "failed", ("0", "57"))
    with pytest.raises(ConfigError, match=r"skidpad_srf: the failed run's solver results are there \(57\)"):
        v.build_and_run(tmp_path, "coarse", ["skidpad_srf"])
    # interrupted before its first write (only postProcessing): nothing to carry on from, and not deleted
    case("straight11", "interrupted", ("0", "postProcessing"))
    with pytest.raises(ConfigError, match="straight11: the interrupted run's solver results"):
        v.build_and_run(tmp_path, "coarse", ["straight11"])
    assert (tmp_path / "coarse" / "straight11" / "openfoam" / "postProcessing").is_dir()
