"""Run an OpenFOAM case written by csm (its own Allrun), with a log and a status file.

The Allrun runs in its own process group (a new session on POSIX, a new process group on Windows),
so that a timeout, a Ctrl-C or a cancelled sweep ends the whole tree it started (blockMesh,
snappyHexMesh, mpirun and its ranks), not only the shell: SIGTERM to the group, then SIGKILL to what
is left after a grace period. No solver outlives ``run_case``.
"""

from __future__ import annotations

import json
import logging
import math
import os
import re
import shutil
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

from vehdyn.errors import ConfigError
from vehdyn.fsutil import atomic_write_text

log = logging.getLogger(__name__)

STATUS = "csm_status.json"
#: seconds between SIGTERM to the run's process group and SIGKILL of what is left
GRACE_S = 10.0
#: longest wall-clock limit accepted [s] (a year: anything longer is a typo, not a limit)
TIMEOUT_MAX_S = 3.2e7
_POLL_S = 0.1


def openfoam_available() -> bool:
    return shutil.which("blockMesh") is not None and shutil.which("simpleFoam") is not None


_TIME_DIR = re.compile(r"[0-9]*\.?[0-9]+(e[+-]?[0-9]+)?")


def solver_results(case_dir: Path) -> list[str]:
    """Solver output in an OpenFOAM case folder that a new Allrun would replace, relative paths, sorted.

    Time folders other than 0 (at the top and in ``processor*``) and ``postProcessing``: what
    Allrun's own guard looks for (it stops rather than delete them; ``CSM_OVERWRITE=1`` overrides).
    """
    case_dir = Path(case_dir)
    out = ["postProcessing"] if (case_dir / "postProcessing").exists() else []
    for d in [case_dir, *sorted(case_dir.glob("processor*"))]:
        for t in d.iterdir() if d.is_dir() else ():
            if t.is_dir() and _TIME_DIR.fullmatch(t.name) and float(t.name) != 0.0:
                out.append(str(t.relative_to(case_dir)))
    return sorted(out)


def check_end_iteration(end_iteration: Any, resume: bool) -> int | None:
    """Validate ``--end``: None, or a whole number of iterations in [1, 1e8], and only when carrying a run on."""
    if end_iteration is not None and (not resume or isinstance(end_iteration, bool) or not isinstance(end_iteration, int)
                                      or not 1 <= end_iteration <= 10**8):
        raise ConfigError(f"--end = {end_iteration!r}: must be a whole number of iterations in [1, 1e8], with --continue")
    return end_iteration


def check_timeout(timeout_s: Any, name: str = "--timeout-s") -> float | None:
    """Validate a wall-clock limit [s]: None (no limit) or a finite number in (0, 3.2e7]."""
    if timeout_s is None:
        return None
    if isinstance(timeout_s, bool) or not isinstance(timeout_s, int | float) or not math.isfinite(timeout_s) \
            or not 0 < timeout_s <= TIMEOUT_MAX_S:
        raise ConfigError(f"{name} = {timeout_s!r}: must be a finite number of seconds in (0, {TIMEOUT_MAX_S:g}] "
                          "(leave it out for no limit)")
    return float(timeout_s)


def _group_alive(pgid: int) -> bool:
    try:
        os.killpg(pgid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # pragma: no cover - a member changed user: count it as alive
        return True
    return True


def _signal_group(proc: subprocess.Popen[bytes], sig: int) -> None:
    if sys.platform == "win32":  # pragma: no cover - no process groups to signal there
        if sig == signal.SIGTERM:
            proc.send_signal(signal.CTRL_BREAK_EVENT)  # type: ignore[attr-defined]
        else:
            subprocess.run(["taskkill", "/F", "/T", "/PID", str(proc.pid)], capture_output=True, check=False)
        return
    try:
        os.killpg(proc.pid, sig)
    except ProcessLookupError:
        pass


def terminate_tree(proc: subprocess.Popen[bytes], grace_s: float = GRACE_S) -> None:
    """End *proc* and every process of its group: SIGTERM, then SIGKILL after *grace_s* [s]."""
    _signal_group(proc, signal.SIGTERM)
    deadline = time.monotonic() + grace_s
    while time.monotonic() < deadline:
        if proc.poll() is not None and (sys.platform == "win32" or not _group_alive(proc.pid)):
            return
        time.sleep(_POLL_S)
    _signal_group(proc, signal.SIGKILL)
    proc.wait()
    # the group's last members die with SIGKILL at once; wait until the kernel has them gone
    t_end = time.monotonic() + 5.0
    while sys.platform != "win32" and _group_alive(proc.pid) and time.monotonic() < t_end:
        time.sleep(_POLL_S)


def run_case(case_dir: Path, n_procs: int = 1, timeout_s: float | None = None, *,
             cancel: threading.Event | None = None, grace_s: float = GRACE_S, resume: bool = False,
             end_iteration: int | None = None) -> dict[str, Any]:
    """Run ``case_dir/Allrun NP``; write ``csm_status.json``.

    A case that already has solver results (:func:`solver_results`: a finished, failed or timed-out
    run) is refused with a ConfigError, unless the environment has ``CSM_OVERWRITE=1``: csm never
    deletes a user's solution.

    Parameters
    ----------
    case_dir : path
        The case's ``openfoam`` folder (with its ``Allrun``).
    n_procs : int
        MPI processes (``Allrun NP``).
    timeout_s : float, optional
        Wall-clock limit [s]; past it the run's whole process group is ended and the case marked
        ``timeout``.
    cancel : threading.Event, optional
        Set by another thread (a sweep being interrupted): the run is ended and marked ``interrupted``.
    grace_s : float
        Seconds between SIGTERM and SIGKILL [s].
    resume : bool
        Carry the case's run on from its latest iteration (``Allrun NP continue [END]``) instead of
        meshing and solving it afresh.
    end_iteration : int, optional
        With *resume*: the iteration to carry on to (else the controlDict's endTime).

    Returns
    -------
    dict
        status (done | failed | timeout | interrupted), seconds, n_procs, log. A Ctrl-C ends the run,
        marks it ``interrupted`` and is raised again.
    """
    timeout_s = check_timeout(timeout_s)
    if isinstance(n_procs, bool) or not isinstance(n_procs, int) or not 1 <= n_procs <= 4096:
        raise ConfigError(f"--np = {n_procs!r}: must be an integer in [1, 4096]")
    case_dir = Path(case_dir).resolve()
    allrun = case_dir / "Allrun"
    if not allrun.is_file():
        raise ConfigError(f"{case_dir}: no Allrun (not an OpenFOAM case written by csm case)")
    check_end_iteration(end_iteration, resume)
    found = [] if resume else solver_results(case_dir)
    if found and os.environ.get("CSM_OVERWRITE") != "1":
        shown = ", ".join(found[:6]) + (f" and {len(found) - 6} more" if len(found) > 6 else "")
        raise ConfigError(f"{case_dir}: already has solver results ({shown}); csm does not run a case over them. "
                          "Carry the run on with its ./Allrun NP continue [END], or copy them elsewhere, or delete them with "
                          "its ./Allclean, or set CSM_OVERWRITE=1 to replace them")
    if not openfoam_available():
        raise ConfigError("OpenFOAM not found on PATH (Debian: apt-get install openfoam)")
    command = ["sh", str(allrun), str(n_procs)] + (["continue"] if resume else []) + \
        ([str(end_iteration)] if end_iteration is not None else [])
    env = dict(os.environ)
    env.setdefault("WM_PROJECT_DIR", "/usr/share/openfoam")
    t0 = time.monotonic()
    log_path = case_dir / "log.Allrun"
    status = "failed"
    interrupted: BaseException | None = None
    kw: dict[str, Any] = ({"creationflags": subprocess.CREATE_NEW_PROCESS_GROUP}  # type: ignore[attr-defined]
                          if sys.platform == "win32" else {"start_new_session": True})
    with log_path.open("w") as fh:
        proc = subprocess.Popen(command, cwd=case_dir, stdout=fh, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                env=env, **kw)
        rc: int | None = None
        try:
            while True:
                try:
                    rc = proc.wait(timeout=_POLL_S)
                    break
                except subprocess.TimeoutExpired:
                    pass
                if timeout_s is not None and time.monotonic() - t0 > timeout_s:
                    status = "timeout"
                    log.warning("%s: over the %g s limit: ending its process group", case_dir, timeout_s)
                    terminate_tree(proc, grace_s)
                    break
                if cancel is not None and cancel.is_set():
                    status = "interrupted"
                    terminate_tree(proc, grace_s)
                    break
            if status == "failed":
                status = "done" if rc == 0 and (case_dir / "csm_done").is_file() else "failed"
                if sys.platform != "win32" and _group_alive(proc.pid):
                    # Allrun returned but left processes behind (a background job): no orphan solvers
                    terminate_tree(proc, grace_s)
        except BaseException as exc:  # Ctrl-C, SystemExit: never leave the solver running
            status = "interrupted"
            interrupted = exc
            terminate_tree(proc, grace_s)
    res = {"status": status, "seconds": round(time.monotonic() - t0, 2), "n_procs": n_procs, "log": str(log_path)}
    write_status(case_dir, res)
    if interrupted is not None:
        raise interrupted
    return res


def write_status(case_dir: Path, res: dict[str, Any]) -> Path:
    """Write ``csm_status.json`` into *case_dir* atomically."""
    return atomic_write_text(Path(case_dir) / STATUS, json.dumps(res, indent=2) + "\n")
