"""Issue 7/14 in CI: the cornering model against its straight-line limit, the skidpad's known physics, and
the noise band every such difference is read against.

Runs the coarse validation cases of cases/validation/ with OpenFOAM (serial, deterministic: the same
binary and inputs give the same numbers), including the straight case with its background grid moved by
half a cell (mesh-placement noise). Differences are judged against the band of
:func:`cfdsetup.validation.compare` (mesh placement + iteration uncertainty).
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import pytest

from cfdsetup.validation import build_and_run, compare

from .openfoam_util import require_openfoam

pytestmark = [pytest.mark.slow, pytest.mark.openfoam]
# Six coarse cases, two at a time: the R = 250 m pair and their half-cell-shifted twins at 600 iterations
# (cases/validation/r250.yaml), the skidpad pair at 300; timings in benchmarks/RESULTS.md (session 17). SRF vs
# MRF at the skidpad (issue 7, within 5 %) runs in the full driver (python -m cfdsetup.validation), not here.
LABELS = ["r250", "r250_shift", "straight20", "straight20_shift", "skidpad_srf", "straight11"]


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    require_openfoam()
    # CSM_VALIDATION_OUT keeps the cases (to write docs/validation.md from the very runs CI made)
    keep = os.environ.get("CSM_VALIDATION_OUT")
    out = Path(keep) if keep else tmp_path_factory.mktemp("validation")
    # two serial cases at a time: the same numbers as one after another (serial OpenFOAM is deterministic), half the time
    return build_and_run(out, "coarse", LABELS, jobs=2)


def test_all_cases_ran_and_did_not_diverge(runs) -> None:
    for label in LABELS:
        assert runs[label]["status"] == "done", label
        assert not runs[label]["diverged"], (label, runs[label]["verdict"])


def test_mesh_placement_noise_is_measured(runs) -> None:
    # the half-cell shift changes the coefficients (a different mesh) but by a bounded amount on drag: a
    # band of more than 10 % would make every drag comparison below meaningless on this mesh. CLA's band is
    # measured and reported, not bounded: on the coarse preset the three-element front wing's 12 mm slots
    # are sub-cell (25 mm cells) and the shift flips the wing between two flow states (front-wing CLA
    # 0.64 vs 0.33, car CLA 1.565 vs 1.247: a 20.7 % band, 2026-12-15; docs/validation.md). With the flaps full
    # span (session 12) it is 0.1 % at 300 iterations and 0.9 % at 1000 (session 13), but one car's number is not yet a bound
    for noise_case in ("straight20", "r250"):  # the straight twin's and the turn's own placement noise
        c = compare(runs, "r250", "straight20", noise_case)
        for k in ("cla_m2", "cda_m2"):
            assert math.isfinite(c[k]["mesh_noise"]) and c[k]["mesh_noise"] > 0.0, (noise_case, k)
        assert c["cda_m2"]["band_pct"] < 10.0, (noise_case, c["cda_m2"])


def test_large_radius_matches_straight_line(runs) -> None:
    # The CSM paper's cross-validation (Table 3): R = 250 m, 20 m/s (0.163 G) against the straight case
    # at 20 m/s, CLA and CDA within 2-3 %. The 7.9 deg sector is nearly the tunnel and both domains share
    # lengths, cell size and refinement, so the drag difference must lie within the paper's 3 % or within
    # the measured noise band, whichever is larger (a difference inside the band is not a result).
    # Each side is the mean of two grid placements (the case and its half-cell-shifted twin), with the band
    # of such a difference: on the coarse mesh the turn's own placement noise is 4 % in drag (r250 against
    # r250_shift, 500-800 iterations, session 17), which the straight twin's shift (1.5 %) does not see, and
    # a single turn case against a single straight one gave +4.8 % at 300 iterations and +2.1 % at 600 on the
    # same meshes (docs/validation.md "Session 17"). 600 iterations: at 300 the turn's rear wing is still
    # falling (0.91 to 0.84 by 500-600). CLA is not asserted: its coarse placement noise is 5-10 %
    # (the underbody gap is 1.4 cells at coarse; earlier cars: ~21 %, the front wing's slot state).
    c = compare(runs, "r250", "straight20", "straight20", placement_means=True)
    assert c["placement_means"], c
    assert abs(c["cda_m2"]["delta_pct"]) <= max(3.0, c["cda_m2"]["band_pct"]), c["cda_m2"]
    assert math.isfinite(c["cla_m2"]["delta_pct"])


def test_skidpad_cornering_physics(runs) -> None:
    # Keogh et al. 2016 (cornering Ahmed body) and the CSM paper: in a tight turn the yaw moment opposes
    # the turn and drag exceeds the straight line. The yaw moment is asserted. The drag rise is not
    # resolved on this car at the coarse preset, so the check is that the turn's drag does not fall
    # resolvably below the straight line's (a difference outside the band the wrong way). The 5/25/42 deg
    # front wing's pair run on to 900 iterations gives +0.6 % in a 1.9 % band (100-iteration windows from
    # 300 to 900: +0.1 to +1.3 %, 2026-12-23, docs/validation.md "Session 11"). Earlier cars gave +4.4 %
    # (session 5) and -0.57 % (that car on a fresh install's strict-retry mesh): the sign of a coarse drag difference of
    # a few per cent is not a result. In CI the skidpad band is the iteration part only (no shifted skidpad
    # twin: CI time); the full driver adds it.
    # The side force is not asserted: its sign depends on the pose. The posed car has 1.6 deg of sideslip
    # (nose out of the turn), and with sidepods and endplates that yaw pushes it outward (side area
    # -0.058 m2 at 300 iterations); the same car with the sideslip removed gives +0.018 +- 0.012 m2 toward
    # the centre, as Keogh's Ahmed body (zero yaw) does (2026-12-15, docs/validation.md).
    c = runs["skidpad_srf"]
    band = compare(runs, "skidpad_srf", "straight11", "skidpad_srf")
    assert c["yaw_moment_nm"] < 0.0, c["yaw_moment_nm"]  # against the turn (turn sense)
    d = band["cda_m2"]
    assert math.isfinite(d["band"]) and d["band"] > 0.0, d
    assert d["delta"] > -d["band"], d  # the turn's drag is not resolvably below the straight line's
    assert all(math.isfinite(c[k]) for k in ("cla_m2", "balance_front", "side_area_m2"))
