"""``csm run``: run the OpenFOAM cases of a built sweep on this machine (done cases are skipped)."""

from __future__ import annotations

import logging
import os
import re
import threading
from collections.abc import Sequence
from concurrent.futures import as_completed
from pathlib import Path
from typing import Any

from vehdyn import interrupt
from vehdyn.errors import ConfigError, DataError
from vehdyn.fsutil import csv_text, write_if_changed

from .build import CASES_DIR, SWEEP_CSV, read_sweep_csv

log = logging.getLogger(__name__)

RUN_CSV = "run.csv"
_CASE_NAME = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.+-]{0,199}")


def built_cases(out_dir: str | Path) -> list[tuple[str, Path]]:
    """(name, case folder) of every built case listed in ``DIR/sweep.csv``, in sweep order.

    Raises
    ------
    DataError
        A row's ``case_dir`` is not ``cases/<name>`` inside the sweep folder (``../x``, an absolute
        path, a link out of it): csm runs only the Allrun files it wrote.
    """
    out = Path(out_dir).resolve()
    cases = []
    for i, r in enumerate(read_sweep_csv(out), start=2):
        if r.get("status") != "built":
            continue
        name, rel = r.get("name") or "", r.get("case_dir") or ""
        p = (out / rel).resolve()
        if rel != f"{CASES_DIR}/{name}" or not check_safe_name(name) or p.parent != (out / CASES_DIR).resolve():
            raise DataError(f"{out / SWEEP_CSV}: line {i}: case_dir = {rel!r}: must be {CASES_DIR}/<name> inside the "
                            "sweep folder (csm runs only the cases it wrote)")
        cases.append((name, p))
    return cases


def check_safe_name(name: str) -> bool:
    """A case name csm writes: letters, digits, ``_ . -`` (no path separators, no ``..``)."""
    return bool(_CASE_NAME.fullmatch(name)) and name not in (".", "..")


def case_done(case_dir: Path) -> bool:
    """A case's OpenFOAM run finished (its Allrun's ``csm_done`` marker)."""
    return (Path(case_dir) / "openfoam" / "csm_done").is_file()


def _run_one(case_dir: Path, n_procs: int, timeout_s: float | None, cancel: threading.Event,
             resume: bool = False, end_iteration: int | None = None) -> dict[str, Any]:
    from ..run import run_case, write_status

    if cancel.is_set():
        return {"status": "interrupted", "seconds": 0.0, "n_procs": n_procs, "log": ""}
    try:
        return run_case(case_dir / "openfoam", n_procs=n_procs, timeout_s=timeout_s, cancel=cancel, resume=resume,
                        end_iteration=end_iteration if resume else None)
    except (ConfigError, OSError) as exc:  # a broken case folder: mark it, go on with the rest
        res = {"status": "failed", "seconds": 0.0, "n_procs": n_procs, "log": "", "error": str(exc)}
        try:
            write_status(case_dir / "openfoam", res)
        except (ConfigError, OSError):
            pass
        return res


def run_sweep(out_dir: str | Path, *, jobs: int = 1, n_procs: int = 1, timeout_s: float | None = None,
              names: Sequence[str] | None = None, progress: bool | None = False, resume: bool = False,
              end_iteration: int | None = None) -> list[dict[str, Any]]:
    """Run the OpenFOAM cases of a built sweep on this machine; done cases are skipped.

    Parameters
    ----------
    out_dir : path
        The sweep folder.
    jobs : int
        Cases run at the same time (each is its own Allrun process tree).
    n_procs : int
        MPI processes per case (``Allrun NP``); ``jobs * n_procs`` processes run at once.
    timeout_s : float, optional
        Wall-clock limit per case [s]; a case over it is marked ``timeout``.
    names : sequence of str, optional
        Only these cases.
    resume : bool
        Cases that are not done but have solver results (stopped, timed out) carry on from their latest
        iteration (``Allrun NP continue``) instead of being refused; cases without results run afresh.
    end_iteration : int, optional
        With *resume*: the iteration those cases carry on to.

    Returns
    -------
    list of dict
        One per case: name, status (done | failed | timeout | skipped_done), seconds, log. Failures
        are marked in the case's ``csm_status.json`` and do not stop the other cases; the same list
        is written to ``DIR/run.csv``.
    """
    from concurrent.futures import ThreadPoolExecutor

    from tqdm import tqdm

    from ..run import check_timeout, openfoam_available, solver_results

    for k, v in (("jobs", jobs), ("n_procs", n_procs)):
        if isinstance(v, bool) or not isinstance(v, int) or v < 1:
            raise ConfigError(f"{k} = {v!r}: must be an integer >= 1")
    timeout_s = check_timeout(timeout_s)
    out = Path(out_dir).resolve()
    cases = built_cases(out)
    if names is not None:
        known = {n for n, _ in cases}
        bad = [n for n in names if n not in known]
        if bad:
            raise ConfigError(f"cases not in {out / SWEEP_CSV}: {', '.join(bad)}")
        cases = [(n, p) for n, p in cases if n in set(names)]
    if not openfoam_available():
        raise ConfigError("OpenFOAM not found on PATH (Debian: apt-get install openfoam)")
    ncpu = os.cpu_count() or 1
    if jobs * n_procs > ncpu:
        log.warning("jobs %d x np %d = %d processes on %d CPU(s): oversubscribed", jobs, n_procs, jobs * n_procs, ncpu)
    results: dict[str, dict[str, Any]] = {}
    todo = []
    for n, p in cases:
        if case_done(p):
            results[n] = {"name": n, "status": "skipped_done", "seconds": 0.0, "log": str(p / "openfoam" / "log.Allrun")}
        else:
            todo.append((n, p))
    if results:
        log.info("%d case(s) already done, skipped", len(results))
    # threads only launch and wait: each case runs in its own Allrun process group, ended on Ctrl-C
    cancel = threading.Event()
    with ThreadPoolExecutor(max_workers=jobs) as ex, \
            tqdm(total=len(todo), desc="csm run", unit="case", disable=None if progress is None else not progress) as bar:
        futs = {ex.submit(_run_one, p, n_procs, timeout_s, cancel, resume and bool(solver_results(p / "openfoam")),
                          end_iteration): n for n, p in todo}
        try:
            for f in as_completed(futs):
                n = futs[f]
                res = dict(f.result(), name=n)
                results[n] = res
                if res["status"] != "done":
                    log.warning("case %s: %s (log: %s)", n, res["status"], res.get("log", ""))
                bar.update(1)
                interrupt.check()
        except BaseException:
            cancel.set()  # every running Allrun group gets SIGTERM (then SIGKILL); queued cases do not start
            for f in futs:
                f.cancel()
            raise
    rows = [results[n] for n, _ in cases]
    write_if_changed(out / RUN_CSV, csv_text(rows, ("name", "status", "seconds", "n_procs", "log")))
    return rows
