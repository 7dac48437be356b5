"""Cluster files of a sweep: a SLURM job array over the OpenFOAM cases, and STAR-CCM+ batch commands.

``submit_slurm.sh`` is one array task per case: ``--ntasks`` per case, the case's own ``Allrun`` with
``NP=$SLURM_NTASKS`` (decomposePar and ``mpirun -np NP`` inside the allocation: Debian's Open MPI
has no SLURM PMI, so ``srun --mpi=pmi2`` is not used), optional ``module load`` lines, sourced
files and environment variables; partition, account, QOS, time limit and memory come from the
sweep spec's ``slurm`` section. A case that is already done (``csm_done``) is skipped, so the
same array can be resubmitted after failures; a case an earlier task left with iterations (its time limit
ran out) is carried on from them (``Allrun NP continue``). Each task writes ``csm_status.json`` like
``csm run`` does, so ``csm collect`` reads cases run either way.

For a cluster with STAR-CCM+, ``starccm_batch.txt`` holds one batch command per case (for a task
farm or GNU parallel) and ``submit_starccm_slurm.sh`` the same as a job array (``-machinefile``
from the allocation).

Every value that reaches a script is validated (names) or shell-quoted (paths, values).
"""

from __future__ import annotations

import re
import shlex
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any

import jinja2

from vehdyn import __version__ as csm_version
from vehdyn.config import check_keys
from vehdyn.errors import ConfigError
from vehdyn.fsutil import write_if_changed

SLURM_KEYS = ("partition", "account", "qos", "time_limit_min", "ntasks", "memory_per_cpu_mb", "max_concurrent",
              "modules", "source", "env", "starccm")
STAR_KEYS = ("ntasks", "time_limit_min", "modules", "args", "executable")
_SLURM_NAME = re.compile(r"^[A-Za-z0-9_.+-]+(,[A-Za-z0-9_.+-]+)*$")  # partition lists: a,b
_MODULE = re.compile(r"^[A-Za-z0-9_.+/-]{1,128}$")
_ENV_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]{0,63}$")
_EXE = re.compile(r"^[A-Za-z0-9_.+/-]{1,256}$")
SCRIPT = "submit_slurm.sh"
STAR_SCRIPT = "submit_starccm_slurm.sh"
STAR_BATCH = "starccm_batch.txt"


def _int(d: Mapping[str, Any], k: str, where: str, default: int | None, lo: int, hi: int) -> int | None:
    if k not in d or d[k] is None:
        return default
    v = d[k]
    if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
        raise ConfigError(f"{where}.{k} = {v!r}: must be an integer in [{lo}, {hi}]")
    return v


def _name(d: Mapping[str, Any], k: str, where: str) -> str | None:
    v = d.get(k)
    if v is None:
        return None
    if not isinstance(v, str) or not _SLURM_NAME.fullmatch(v):
        raise ConfigError(f"{where}.{k} = {v!r}: must be a SLURM name (letters, digits, _ . + -; comma-separated list)")
    return v


def _strings(d: Mapping[str, Any], k: str, where: str, pattern: re.Pattern[str] | None = None) -> tuple[str, ...]:
    v = d.get(k) or []
    if not isinstance(v, list):
        raise ConfigError(f"{where}.{k} = {v!r}: must be a list")
    out = []
    for i, s in enumerate(v):
        if not isinstance(s, str) or not s or any(ord(c) < 32 or ord(c) == 127 for c in s):
            raise ConfigError(f"{where}.{k}[{i}] = {s!r}: must be one line of text (no control characters)")
        if pattern is not None and not pattern.fullmatch(s):
            raise ConfigError(f"{where}.{k}[{i}] = {s!r}: must match {pattern.pattern}")
        out.append(s)
    return tuple(out)


@dataclass(frozen=True, slots=True, kw_only=True)
class StarBatchSpec:
    """STAR-CCM+ batch runs on a cluster (``slurm.starccm`` in the sweep spec)."""

    ntasks: int = 8
    time_limit_min: int = 480
    modules: tuple[str, ...] = ()
    args: tuple[str, ...] = ()  #: extra starccm+ arguments (e.g. -power), shell-quoted
    executable: str = "starccm+"

    @classmethod
    def from_mapping(cls, d: Mapping[str, Any], where: str = "slurm.starccm") -> StarBatchSpec:
        check_keys(d, where, optional=STAR_KEYS)
        exe = d.get("executable", "starccm+")
        if not isinstance(exe, str) or not _EXE.fullmatch(exe):
            raise ConfigError(f"{where}.executable = {exe!r}: must be a command name or path (no spaces)")
        return cls(ntasks=_int(d, "ntasks", where, 8, 1, 100000) or 8,
                   time_limit_min=_int(d, "time_limit_min", where, 480, 1, 525600) or 480,
                   modules=_strings(d, "modules", where, _MODULE), args=_strings(d, "args", where), executable=exe)


@dataclass(frozen=True, slots=True, kw_only=True)
class SlurmSpec:
    """SLURM settings of a sweep (the spec's ``slurm`` section); defaults suit a small cluster."""

    partition: str | None = None
    account: str | None = None
    qos: str | None = None
    time_limit_min: int = 240  #: per array task [min]
    ntasks: int = 1  #: MPI ranks per case (default: the base case's openfoam.n_procs)
    memory_per_cpu_mb: int | None = None
    max_concurrent: int | None = None  #: array throttle (%N)
    modules: tuple[str, ...] = ()  #: module load ... (validated names)
    source: tuple[str, ...] = ()  #: files sourced before the run, e.g. an OpenFOAM bashrc (quoted)
    env: tuple[tuple[str, str], ...] = ()  #: exported variables (names validated, values quoted)
    starccm: StarBatchSpec = field(default_factory=StarBatchSpec)

    @classmethod
    def from_mapping(cls, d: Mapping[str, Any], default_ntasks: int = 1, where: str = "slurm") -> SlurmSpec:
        check_keys(d, where, optional=SLURM_KEYS)
        env_raw = d.get("env") or {}
        if not isinstance(env_raw, Mapping):
            raise ConfigError(f"{where}.env = {env_raw!r}: must map variable names to values")
        env = []
        for k, v in sorted(env_raw.items(), key=lambda kv: str(kv[0])):
            if not isinstance(k, str) or not _ENV_NAME.fullmatch(k):
                raise ConfigError(f"{where}.env: {k!r} is not a shell variable name")
            if isinstance(v, bool) or not isinstance(v, str | int | float) or any(ord(c) < 32 for c in str(v)):
                raise ConfigError(f"{where}.env.{k} = {v!r}: must be one line of text or a number")
            env.append((k, str(v)))
        return cls(partition=_name(d, "partition", where), account=_name(d, "account", where), qos=_name(d, "qos", where),
                   time_limit_min=_int(d, "time_limit_min", where, 240, 1, 525600) or 240,
                   ntasks=_int(d, "ntasks", where, default_ntasks, 1, 100000) or 1,
                   memory_per_cpu_mb=_int(d, "memory_per_cpu_mb", where, None, 1, 10_000_000),
                   max_concurrent=_int(d, "max_concurrent", where, None, 1, 100000),
                   modules=_strings(d, "modules", where, _MODULE), source=_strings(d, "source", where), env=tuple(env),
                   starccm=StarBatchSpec.from_mapping(d.get("starccm") or {}, f"{where}.starccm"))


_HEADER = """#!/bin/bash
{{ intro }}
#SBATCH --job-name={{ job_name }}
#SBATCH --array=0-{{ n - 1 }}{% if s.max_concurrent %}%{{ s.max_concurrent }}{% endif %}
#SBATCH --ntasks={{ ntasks }}
#SBATCH --cpus-per-task=1
#SBATCH --time={{ time_limit_min }}
#SBATCH --output=logs/{{ log_prefix }}_%A_%a.out
{% if s.partition %}#SBATCH --partition={{ s.partition }}
{% endif %}{% if s.account %}#SBATCH --account={{ s.account }}
{% endif %}{% if s.qos %}#SBATCH --qos={{ s.qos }}
{% endif %}{% if s.memory_per_cpu_mb %}#SBATCH --mem-per-cpu={{ s.memory_per_cpu_mb }}
{% endif %}
if [ -z "${SLURM_ARRAY_TASK_ID:-}" ]; then
    # run by hand (not by SLURM): submit this script as the array, from the sweep folder
    cd "$(dirname "$0")" || exit 1
    mkdir -p logs
    exec sbatch "$@" "$(basename "$0")"
fi
SWEEP_DIR="${CSM_SWEEP_DIR:-${SLURM_SUBMIT_DIR:-$PWD}}"
cd "$SWEEP_DIR" || exit 2
if [ ! -f sweep.csv ]; then
    echo "csm: $SWEEP_DIR is not a csm sweep folder: submit from it (cd DIR && sbatch {{ script }})" >&2
    exit 2
fi
CASES=(
{% for c in cases %}    {{ c | sh }}
{% endfor %})
CASE="${CASES[$SLURM_ARRAY_TASK_ID]}"
{% if modules %}command -v module > /dev/null 2>&1 || . /etc/profile.d/modules.sh
{% for m in modules %}module load {{ m }}
{% endfor %}{% endif %}{% for f in s.source %}. {{ f | sh }}
{% endfor %}{% for k, v in s.env %}export {{ k }}={{ v | sh }}
{% endfor %}"""

_OPENFOAM = _HEADER + """
# --- one OpenFOAM case: its own Allrun, NP = the task's allocation -----------------------------
cd "$CASE/openfoam" || exit 2
if [ -f csm_done ]; then
    echo "csm: $CASE already done, skipped"
    exit 0
fi
NP="${SLURM_NTASKS:-1}"
echo "csm: $CASE on $(hostname) with NP=$NP (array task $SLURM_ARRAY_TASK_ID of job ${SLURM_ARRAY_JOB_ID:-?})"
SECONDS=0
status=0
# an earlier task stopped by its time limit (or a node failure) left iterations behind: carry them on
# (Allrun NP continue) rather than have Allrun refuse to run over them
MODE=""
for d in [1-9]* 0.[0-9]* processor*/[1-9]* processor*/0.[0-9]*; do
    if [ -d "$d" ]; then MODE=continue; break; fi
done
if [ -n "$MODE" ]; then
    echo "csm: $CASE has iterations from an earlier task: carrying them on (Allrun $NP continue)"
    sh ./Allrun "$NP" continue >> log.Allrun 2>&1 || status=$?
else
    sh ./Allrun "$NP" > log.Allrun 2>&1 || status=$?
fi
result=failed
if [ "$status" -eq 0 ] && [ -f csm_done ]; then result=done; fi
printf '{\\n  "status": "%s",\\n  "seconds": %s,\\n  "n_procs": %s,\\n  "log": "%s",\\n  "runner": "slurm",\\n  "job": "%s"\\n}\\n' \\
    "$result" "$SECONDS" "$NP" "$PWD/log.Allrun" "${SLURM_ARRAY_JOB_ID:-}_${SLURM_ARRAY_TASK_ID}" > csm_status.json
echo "csm: $CASE $result in ${SECONDS} s (log: $PWD/log.Allrun)"
if [ "$result" = done ]; then exit 0; fi
if [ "$status" -ne 0 ]; then exit "$status"; fi
exit 1
"""

_STAR = _HEADER + """
# --- one STAR-CCM+ case: its macro in batch, on the task's allocation ---------------------------
MACROS=(
{% for m in macros %}    {{ m | sh }}
{% endfor %})
cd "$CASE/starccm" || exit 2
MACHINES="machinefile.${SLURM_JOB_ID:-0}"
scontrol show hostnames "${SLURM_JOB_NODELIST:-$(hostname)}" > "$MACHINES"
echo "csm: $CASE with STAR-CCM+ on ${SLURM_NTASKS:-1} processes"
exec {{ exe | sh }} -np "${SLURM_NTASKS:-1}" -machinefile "$MACHINES"{% for a in args %} {{ a | sh }}{% endfor %} \\
    -new -batch "${MACROS[$SLURM_ARRAY_TASK_ID]}"
"""


def _sh(value: Any) -> str:
    return shlex.quote(str(value))


@lru_cache(maxsize=1)
def _env() -> jinja2.Environment:
    env = jinja2.Environment(undefined=jinja2.StrictUndefined, keep_trailing_newline=True, autoescape=False)
    env.filters["sh"] = _sh
    return env


def render_openfoam_array(sweep_name: str, cases: Sequence[str], spec: SlurmSpec) -> str:
    """Text of ``submit_slurm.sh`` for *cases* (folders relative to the sweep folder)."""
    if not cases:
        raise ConfigError("no built cases: nothing to submit")
    intro = (f"# csm {csm_version}: SLURM job array over the {len(cases)} OpenFOAM case(s) of sweep {sweep_name}.\n"
             f"#   ./{SCRIPT} [sbatch options]      submits it (or: cd SWEEP_DIR && sbatch {SCRIPT})\n"
             "# One array task per case: the case's own Allrun with NP = $SLURM_NTASKS (decomposePar, mpirun\n"
             "# inside the allocation). Cases already done are skipped: resubmit after failures; cases a\n"
             "# timed-out task left with iterations carry on from them.")
    return _env().from_string(_OPENFOAM).render(
        intro=intro, job_name=f"csm_{sweep_name}"[:64], n=len(cases), s=spec, ntasks=spec.ntasks,
        time_limit_min=spec.time_limit_min, log_prefix="openfoam", script=SCRIPT, cases=list(cases),
        modules=list(spec.modules))


def render_starccm_array(sweep_name: str, cases: Sequence[str], macros: Sequence[str], spec: SlurmSpec) -> str:
    """Text of ``submit_starccm_slurm.sh``: one STAR-CCM+ batch run per array task."""
    st = spec.starccm
    intro = (f"# csm {csm_version}: SLURM job array over the {len(cases)} STAR-CCM+ case(s) of sweep {sweep_name}.\n"
             f"#   ./{STAR_SCRIPT} [sbatch options]   submits it (licence options: slurm.starccm.args / env)\n"
             "# One array task per case: the case's macro in batch (-new), -np $SLURM_NTASKS, machinefile\n"
             "# from the allocation.")
    return _env().from_string(_STAR).render(
        intro=intro, job_name=f"csm_star_{sweep_name}"[:64], n=len(cases), s=spec, ntasks=st.ntasks,
        time_limit_min=st.time_limit_min, log_prefix="starccm", script=STAR_SCRIPT, cases=list(cases),
        modules=list(spec.modules) + list(st.modules), macros=list(macros), exe=st.executable, args=list(st.args))


def starccm_batch_lines(cases: Sequence[str], macros: Sequence[str], spec: SlurmSpec) -> str:
    """One shell command per case (run from the sweep folder), e.g. for GNU parallel or a task farm."""
    st = spec.starccm
    extra = "".join(f" {_sh(a)}" for a in st.args)
    head = (f"# csm {csm_version}: STAR-CCM+ batch commands, one case per line; run from the sweep folder\n"
            f"#   (e.g. parallel -j 2 < {STAR_BATCH}). NP per case: slurm.starccm.ntasks.\n")
    return head + "".join(f"cd {_sh(c + '/starccm')} && {_sh(st.executable)} -np {st.ntasks}{extra} -new -batch "
                          f"{_sh(m)}\n" for c, m in zip(cases, macros, strict=True))


def write_cluster_files(out: Path, sweep_name: str, solvers: Sequence[str], slurm: SlurmSpec,
                        case_dirs: Sequence[str]) -> list[Path]:
    """Write (or leave untouched when unchanged) the SLURM and STAR-CCM+ files of a sweep.

    Parameters
    ----------
    out : Path
        The sweep folder.
    sweep_name : str
        The sweep's name (job names).
    solvers : sequence of str
        The base case's solvers (``openfoam``, ``starccm``): which files are written.
    slurm : SlurmSpec
        The sweep spec's ``slurm`` section.
    case_dirs : sequence of str
        Built case folders, relative to *out*; none: the cluster files are removed.
    """
    written = []
    (out / "logs").mkdir(exist_ok=True)
    if not case_dirs:
        for n in (SCRIPT, STAR_SCRIPT, STAR_BATCH):
            (out / n).unlink(missing_ok=True)
        return []
    if "openfoam" in solvers:
        p = out / SCRIPT
        write_if_changed(p, render_openfoam_array(sweep_name, case_dirs, slurm), mode=0o755)
        written.append(p)
    if "starccm" in solvers:
        macros = []
        for c in case_dirs:
            java = sorted((out / c / "starccm").glob("*.java"))
            if len(java) != 1:
                raise ConfigError(f"{out / c / 'starccm'}: expected one STAR-CCM+ macro (*.java), found {len(java)}")
            macros.append(java[0].name)
        p = out / STAR_SCRIPT
        write_if_changed(p, render_starccm_array(sweep_name, case_dirs, macros, slurm), mode=0o755)
        written.append(p)
        p = out / STAR_BATCH
        write_if_changed(p, starccm_batch_lines(case_dirs, macros, slurm))
        written.append(p)
    return written
