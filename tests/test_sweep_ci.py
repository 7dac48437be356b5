"""The CI sweep end to end with OpenFOAM: build cases/sweep_ci.yaml, csm run, csm collect (~15 s)."""

from __future__ import annotations

import json
import math

import pytest

from cfdsetup.collect import read_aeromap_table
from cfdsetup.sweep_cli import collect_main, run_main, sweep_main

from .conftest import CASES
from .openfoam_util import require_openfoam

pytestmark = [pytest.mark.slow, pytest.mark.openfoam]


def test_ci_sweep_build_run_collect(tmp_path, capsys) -> None:
    require_openfoam()
    out = tmp_path / "sweep_ci"
    assert sweep_main([str(CASES / "sweep_ci.yaml"), "-o", str(out), "--no-progress"]) == 0
    # two cases at a time, serial each: 2 OpenFOAM processes at most
    assert run_main([str(out), "--jobs", "2", "--np", "1", "--no-progress"]) == 0
    for n in ("c_v10", "c_v11"):
        st = json.loads((out / "cases" / n / "openfoam" / "csm_status.json").read_text())
        assert st["status"] == "done", (out / "cases" / n / "openfoam" / "log.Allrun").read_text()[-2000:]
    # resumable: a second run skips the done cases
    assert run_main([str(out), "--jobs", "2", "--no-progress"]) == 0
    assert "2 skipped_done" in capsys.readouterr().out
    assert collect_main([str(out)]) == 0
    df = read_aeromap_table(out)
    assert list(df["name"]) == ["c_v10", "c_v11"]
    assert (df["iterations"] == 60).all()
    for k in ("cla_m2", "cda_m2", "side_area_m2", "balance_front", "cop_from_front_axle_m", "yaw_moment_nm",
              "roll_moment_nm"):
        assert all(math.isfinite(x) for x in df[k]), k
    # drag is a force against the motion: positive and of a car's size once past the start-up transient (a
    # tail mean of 10 or 20 iterations is not: the 11 m/s case's CDA swings -1.08 -> +1.55 m2 over them, then
    # settles at 0.84-0.98 from iteration 20 to 60; cases/sweep_ci.yaml)
    assert (df["cda_m2"] > 0.3).all() and (df["cda_m2"] < 5.0).all()
    assert (out / "plots" / "coefficients_vs_speed.png").is_file()
