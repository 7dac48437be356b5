"""The team car through snappyHexMesh (slow): the repaired, CAD-framed, sunk-wheel parts mesh."""

from __future__ import annotations

import json
import os
import re
import subprocess

import pytest

from cfdsetup.case import prepare_case, write_case
from cfdsetup.config import CaseConfig

from .cad_car import team_case
from .conftest import CASES
from .openfoam_util import require_openfoam

pytestmark = [pytest.mark.slow, pytest.mark.openfoam]


def _run(cmd: list[str], cwd) -> None:
    env = dict(os.environ, WM_PROJECT_DIR=os.environ.get("WM_PROJECT_DIR", "/usr/share/openfoam"))
    r = subprocess.run(["nice", "-n", "10", *cmd], cwd=cwd, env=env, capture_output=True, text=True, timeout=1200)
    assert r.returncode == 0, f"{cmd[0]} failed:\n{r.stdout[-2000:]}\n{r.stderr[-2000:]}"


def test_team_car_meshes_with_per_part_levels(tmp_path) -> None:
    require_openfoam()
    raw = team_case(tmp_path, repair=True)
    raw["solvers"] = ["openfoam"]
    raw["mesh"] = {"preset": "coarse", "parts": {"front_wing": {"level": [4, 5]}}}
    out = write_case(prepare_case(CaseConfig.from_mapping(raw, CASES.resolve())), tmp_path / "case", previews=False)
    of = out / "openfoam"
    _run(["./Allrun", "1", "mesh"], of)  # blockMesh, surfaceFeatureExtract, snappyHexMesh, checkMesh, mesh report
    boundary = (of / "constant" / "polyMesh" / "boundary").read_text()
    faces = {m.group(1): int(m.group(2)) for m in re.finditer(r"\n\s*(\w+)\s*\{[^}]*?nFaces\s+(\d+);", boundary)}
    for name in ("floor", "monocoque", "nose", "front_wing", "rear_wing", "side_pod_l", "side_pod_r",
                 "wheel_fl", "wheel_fr", "wheel_rl", "wheel_rr"):
        assert faces.get(name, 0) > 50, (name, faces.get(name))  # every part is in the mesh as its own patch
    log = (of / "constant" / "polyMesh" / "owner").read_text(errors="replace")
    cells = int(re.search(r"nCells:\s*(\d+)", log).group(1))
    assert 20_000 < cells < 300_000  # coarse: ~77k cells on this car (benchmarks/RESULTS.md)
    # issue 14: the near-wall mesh a team car gets. With the relaxed layer stage this car's floor (24 mm above
    # the ground) and front wing kept 6 wrongly oriented face pyramids (checkMesh failed, 97.9 % layers);
    # Allrun's strict retry gives a clean mesh with layers on 94.8 % of the wall faces (2026-12-15)
    rep = json.loads((of / "csm_mesh_report.json").read_text())
    assert rep["checkmesh_ok"] is True, rep.get("checkmesh_failures")
    assert rep["layer_coverage_pct"] >= 80.0 and not rep["warnings"], rep["warnings"]  # the target
