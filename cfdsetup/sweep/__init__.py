"""Aeromap sweeps: many cornering CFD cases from one sweep spec (grid, CSV table or Latin hypercube).

A sweep spec names a base case (the case YAML of ``csm case``) and the points: values of any of
the operating point (``radius_m``, ``speed_m_s``, ``lateral_accel_g``), the ride heights
(``ride_height_front_m``, ``ride_height_rear_m``) and extra pose offsets (``extra_yaw_deg``,
``extra_roll_deg``, ``extra_steer_deg``; degrees at this edge only, radians inside). Every point is
solved by vehdyn; points the car cannot drive (above the lateral-acceleration cap, a saturated
axle, a part in the ground) are skipped with the reason, never fatal.

Layout of a sweep folder::

    DIR/sweep.csv            every point: inputs, derived operating point, status, reason, case, disk
    DIR/sweep.json           what was built (spec name, csm version, counts)
    DIR/cases/<name>/        one complete case per built point (write_case layout + csm_point.json)
    DIR/store/<sha256>       content-addressed geometry, hard-linked into the cases (read-only)
    DIR/submit_slurm.sh      SLURM job array over the OpenFOAM cases (cfdsetup.slurm)
    DIR/starccm_batch.txt    STAR-CCM+ batch commands (+ submit_starccm_slurm.sh) when solvers has starccm

Guarantees: deterministic names and files; a re-run of the same spec changes nothing (no file is
rewritten); a changed spec rebuilds only the points whose resolved inputs changed (sha256 of the
point's case mapping, the referenced vehicle/tyre/part files and the csm version, kept per case in
``csm_point.json``); a case appears under ``cases/`` only complete (written in ``.staging/`` and
renamed into place), so a build killed mid-way leaves no half case and completes when re-run.

Modules: :mod:`~cfdsetup.sweep.points` (variables, names, grid/table/LHS rows), :mod:`~cfdsetup.sweep.spec`
(spec, points, straight references, fingerprints), :mod:`~cfdsetup.sweep.build`
(presolve, case writing, ``sweep.csv``), :mod:`~cfdsetup.sweep.store` (shared geometry),
:mod:`~cfdsetup.sweep.converged` (``--at-converged``) and :mod:`~cfdsetup.sweep.run` (``csm run``).
"""

from .build import (
    CASES_DIR,
    CSV_COLUMNS,
    POINT_FILE,
    STAGING_DIR,
    SWEEP_CSV,
    BuildReport,
    ReasonCode,
    build_sweep,
    read_sweep_csv,
)
from .converged import CONVERGED_COLUMNS, CONVERGED_CSV, at_converged, write_converged_csv
from .fingerprint import writer_fingerprint
from .points import VARIABLES, case_name, quantize, token
from .run import RUN_CSV, built_cases, case_done, run_sweep
from .spec import SweepPoint, SweepSpec, load_sweep
from .store import STORE_DIR, link_into_store

__all__ = [
    "BuildReport", "CASES_DIR", "CONVERGED_COLUMNS", "CONVERGED_CSV", "CSV_COLUMNS", "POINT_FILE", "RUN_CSV",
    "ReasonCode", "STAGING_DIR", "STORE_DIR", "SWEEP_CSV", "SweepPoint", "SweepSpec", "VARIABLES", "at_converged",
    "build_sweep", "built_cases", "case_done", "case_name", "link_into_store", "load_sweep", "quantize",
    "read_sweep_csv", "run_sweep", "token", "write_converged_csv", "writer_fingerprint",
]
