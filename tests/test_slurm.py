"""SLURM job array of a sweep: script content and syntax, the script's logic run by hand, and a real
single-node SLURM (munge + slurmctld + slurmd started by the fixture under a temporary folder, with
their own ports and munge socket; stopped by PID, only what the fixture started)."""

from __future__ import annotations

import json
import os
import shutil
import socket
import subprocess
import tempfile
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest

from cfdsetup.slurm import SlurmSpec, render_openfoam_array
from cfdsetup.sweep import SweepSpec, build_sweep
from vehdyn.errors import ConfigError

from .conftest import CASES
from .openfoam_util import require_openfoam

CI_OVER = {"mesh": {"preset": "coarse", "background_cell_m": 0.7, "aero_level": 2, "feature_level": 1},
           "solvers": ["openfoam"], "openfoam": {"iterations": 5, "write_interval": 5}}

STANDIN_ALLRUN = """#!/bin/sh
# stand-in for a case's Allrun: records NP and the array task, fails if asked to
cd "${0%/*}" || exit 1
rm -f csm_done
echo "$1" > np.txt
echo "${SLURM_ARRAY_TASK_ID:-none}" > task.txt
[ -f fail_me ] && exit 3
touch csm_done
"""


def sweep(tmp: Path, slurm: dict[str, Any], overrides: dict[str, Any] | None = None, **top: Any) -> Path:
    s = SweepSpec.from_mapping({"name": "sl", "base": str(CASES / "skidpad.yaml"), "overrides": overrides or CI_OVER,
                                "points": {"grid": {"speed_m_s": [10.0, 11.0]}}, "straight_reference": False,
                                "slurm": slurm, **top}, CASES)
    build_sweep(s, tmp)
    return tmp


def standin(out: Path, fail: tuple[str, ...] = ()) -> None:
    for c in (out / "cases").iterdir():
        a = c / "openfoam" / "Allrun"
        a.write_text(STANDIN_ALLRUN)
        a.chmod(0o755)
        if c.name in fail:
            (c / "openfoam" / "fail_me").touch()


def test_script_content_and_syntax(tmp_path) -> None:
    out = sweep(tmp_path, {"partition": "cpu,long", "account": "fsae", "qos": "normal", "time_limit_min": 90, "ntasks": 4,
                           "memory_per_cpu_mb": 2000, "max_concurrent": 8, "modules": ["openfoam/v2312"],
                           "source": ["/opt/open foam/etc/bashrc"], "env": {"OMP_NUM_THREADS": 1, "TAG": "a b'$(x)"}})
    text = (out / "submit_slurm.sh").read_text()
    for line in ("#SBATCH --array=0-1%8", "#SBATCH --ntasks=4", "#SBATCH --time=90", "#SBATCH --partition=cpu,long",
                 "#SBATCH --account=fsae", "#SBATCH --qos=normal", "#SBATCH --mem-per-cpu=2000",
                 "module load openfoam/v2312", ". '/opt/open foam/etc/bashrc'", "export OMP_NUM_THREADS=1",
                 "export TAG='a b'\"'\"'$(x)'", "    cases/c_v10\n    cases/c_v11\n", 'sh ./Allrun "$NP"',
                 'NP="${SLURM_NTASKS:-1}"'):
        assert line in text, line
    assert os.access(out / "submit_slurm.sh", os.X_OK)
    r = subprocess.run(["bash", "-n", str(out / "submit_slurm.sh")], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    # defaults: ntasks from the base case's openfoam.n_procs, no partition line
    d = render_openfoam_array("x", ["cases/a"], SlurmSpec.from_mapping({}, default_ntasks=3))
    assert "#SBATCH --ntasks=3" in d and "--partition" not in d and "#SBATCH --array=0-0\n" in d


@pytest.mark.parametrize("slurm,match", [
    ({"partition": "a b"}, "slurm.partition"), ({"modules": ["x; reboot"]}, r"slurm.modules\[0\]"),
    ({"env": {"1X": "a"}}, "not a shell variable"), ({"ntasks": 0}, "slurm.ntasks"), ({"walltime": 3}, "unknown key"),
    ({"starccm": {"executable": "star ccm"}}, "slurm.starccm.executable"),
])
def test_bad_slurm_settings(slurm, match) -> None:
    with pytest.raises(ConfigError, match=match):
        SlurmSpec.from_mapping(slurm)


def test_array_task_logic_by_hand(tmp_path) -> None:
    # the script as SLURM runs it, without SLURM: task 1 of the array, 3 tasks allocated
    out = sweep(tmp_path, {"ntasks": 3, "env": {"TAG": "$(touch pwned)"}})
    standin(out)
    env = dict(os.environ, SLURM_ARRAY_TASK_ID="1", SLURM_NTASKS="3", SLURM_SUBMIT_DIR=str(out), SLURM_ARRAY_JOB_ID="7")
    r = subprocess.run(["bash", str(out / "submit_slurm.sh")], cwd="/", env=env, capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
    case = out / "cases" / "c_v11" / "openfoam"
    assert (case / "np.txt").read_text().strip() == "3"
    st = json.loads((case / "csm_status.json").read_text())
    assert st["status"] == "done" and st["n_procs"] == 3 and st["job"] == "7_1"
    assert not (out / "cases" / "c_v10" / "openfoam" / "np.txt").exists()
    assert not list(Path("/").glob("pwned")) and not list(out.rglob("pwned"))  # the value stayed a value
    # a done case is skipped; a folder that is not a sweep is refused
    r = subprocess.run(["bash", str(out / "submit_slurm.sh")], cwd="/", env=env, capture_output=True, text=True)
    assert "already done, skipped" in r.stdout
    r = subprocess.run(["bash", str(out / "submit_slurm.sh")], env=dict(env, SLURM_SUBMIT_DIR=str(tmp_path / "cases")),
                       capture_output=True, text=True)
    assert r.returncode == 2 and "not a csm sweep folder" in r.stderr


def test_a_timed_out_task_is_carried_on_by_the_next(tmp_path) -> None:
    # SLURM ends a task at its time limit with the case half solved; resubmitting used to mesh and solve it afresh
    # over the earlier iterations (now Allrun refuses that): the task carries the run on instead
    out = sweep(tmp_path, {"ntasks": 2})
    for c in (out / "cases").iterdir():
        (c / "openfoam" / "Allrun").write_text('echo "$*" > args.txt\ntouch csm_done\n')
    stopped = out / "cases" / "c_v10" / "openfoam"
    (stopped / "processor1" / "200").mkdir(parents=True)
    (stopped / "log.Allrun").write_text("the first task's log\n")
    env = dict(os.environ, SLURM_NTASKS="2", SLURM_SUBMIT_DIR=str(out), SLURM_ARRAY_JOB_ID="8")
    for task, case, args in (("0", stopped, "2 continue"), ("1", out / "cases" / "c_v11" / "openfoam", "2")):
        r = subprocess.run(["bash", str(out / "submit_slurm.sh")], cwd="/", env=env | {"SLURM_ARRAY_TASK_ID": task},
                           capture_output=True, text=True)
        assert r.returncode == 0, r.stdout + r.stderr
        assert (case / "args.txt").read_text().strip() == args
        assert json.loads((case / "csm_status.json").read_text())["status"] == "done"
        assert ("carrying them on (Allrun 2 continue)" in r.stdout) is (case == stopped)
    assert (stopped / "log.Allrun").read_text().startswith("the first task's log\n")  # appended, not replaced


def test_starccm_batch_files(tmp_path) -> None:
    pytest.importorskip("cfdsetup.starccm")
    over = dict(CI_OVER, solvers=["openfoam", "starccm"])
    out = sweep(tmp_path, {"starccm": {"ntasks": 16, "modules": ["starccm/18.04"], "args": ["-power"]}}, overrides=over)
    lines = [x for x in (out / "starccm_batch.txt").read_text().splitlines() if not x.startswith("#")]
    assert len(lines) == 2
    for line, case in zip(lines, ("c_v10", "c_v11"), strict=True):
        macro = next((out / "cases" / case / "starccm").glob("*.java")).name
        assert line == f"cd cases/{case}/starccm && starccm+ -np 16 -power -new -batch {macro}"
    text = (out / "submit_starccm_slurm.sh").read_text()
    assert "#SBATCH --ntasks=16" in text and "module load starccm/18.04" in text and "-machinefile" in text
    assert subprocess.run(["bash", "-n", str(out / "submit_starccm_slurm.sh")]).returncode == 0


# ----------------------------------------------------------------------------------------------
# a real single-node SLURM
# ----------------------------------------------------------------------------------------------

@dataclass
class Cluster:
    env: dict[str, str]
    root: Path

    def submit(self, script: Path, *args: str) -> str:
        r = subprocess.run([str(script), "--parsable", *args], env=self.env, capture_output=True, text=True, timeout=30)
        assert r.returncode == 0, r.stdout + r.stderr
        return r.stdout.strip().split(";")[0]

    def wait(self, job: str, timeout_s: float) -> dict[str, int]:
        """Poll until the array is gone from the queue; exit code of each array task."""
        t0 = time.monotonic()
        while subprocess.run(["squeue", "-h", "-j", job], env=self.env, capture_output=True, text=True).stdout.strip():
            assert time.monotonic() - t0 < timeout_s, f"job {job} still queued/running after {timeout_s} s"
            time.sleep(0.5)
        show = subprocess.run(["scontrol", "-o", "show", "job", job], env=self.env, capture_output=True, text=True).stdout
        codes = {}
        for line in show.splitlines():
            f = dict(kv.split("=", 1) for kv in line.split() if "=" in kv)
            codes[f.get("ArrayTaskId", "0")] = int(f["ExitCode"].split(":")[0])
        return codes


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _wait_file(p: Path, timeout_s: float = 10.0) -> int:
    t0 = time.monotonic()
    while not (p.is_file() and p.read_text().strip()):
        if time.monotonic() - t0 > timeout_s:
            raise RuntimeError(f"{p} did not appear")
        time.sleep(0.05)
    return int(p.read_text().split()[0])


def _stop(pid: int) -> None:
    try:
        os.kill(pid, 15)
    except ProcessLookupError:
        return
    t0 = time.monotonic()
    while time.monotonic() - t0 < 10:
        try:
            stat = Path(f"/proc/{pid}/stat").read_text().split(")")[-1].split()[0]
        except OSError:
            return
        if stat == "Z":  # a stopped daemon can linger as a zombie: stopped
            return
        time.sleep(0.1)


@pytest.fixture(scope="module")
def cluster() -> Iterator[Cluster]:
    need = ("munged", "mungekey", "slurmctld", "slurmd", "sbatch", "squeue", "scontrol", "sinfo")
    missing = [x for x in need if shutil.which(x) is None]
    if missing:
        if os.environ.get("CSM_REQUIRE_OPENFOAM"):  # CI (.ci/run) installs SLURM next to OpenFOAM
            pytest.fail(f"SLURM test needs {', '.join(missing)} (apt-get install slurmctld slurmd slurm-client munge)")
        pytest.skip(f"SLURM not installed ({', '.join(missing)})")
    if os.geteuid() != 0:
        pytest.skip("a throw-away single-node SLURM needs root (SlurmUser=root, as in the reference notes)")
    root = Path(tempfile.mkdtemp(prefix="csm-slurm-", dir="/tmp"))  # short: the munge socket path has a limit
    root.chmod(0o755)
    mdir = root / "munge"
    mdir.mkdir(mode=0o755)
    pids: list[int] = []
    host = socket.gethostname().split(".")[0]
    try:
        subprocess.run(["mungekey", "--create", f"--keyfile={mdir / 'munge.key'}"], check=True, capture_output=True)
        sock = mdir / "munge.sock"
        subprocess.run(["munged", "--force", f"--socket={sock}", f"--key-file={mdir / 'munge.key'}",
                        f"--pid-file={mdir / 'munged.pid'}", f"--log-file={mdir / 'munged.log'}",
                        f"--seed-file={mdir / 'munged.seed'}"], check=True, capture_output=True)
        pids.append(_wait_file(mdir / "munged.pid"))
        for d in ("state", "spool", "log"):
            (root / d).mkdir()
        conf = root / "slurm.conf"
        conf.write_text("\n".join([
            "ClusterName=csmtest", f"SlurmctldHost={host}(127.0.0.1)", f"SlurmctldPort={_free_port()}",
            f"SlurmdPort={_free_port()}", "SlurmUser=root", "SlurmdUser=root", "AuthType=auth/munge", "CredType=cred/munge",
            f"AuthInfo=socket={sock}", "MpiDefault=none", "ProctrackType=proctrack/linuxproc", "TaskPlugin=task/none",
            "JobAcctGatherType=jobacct_gather/none", "AccountingStorageType=accounting_storage/none",
            "SchedulerType=sched/backfill", "SelectType=select/cons_tres", "SelectTypeParameters=CR_Core",
            "ReturnToService=2", "MailProg=/bin/true", f"StateSaveLocation={root / 'state'}",
            f"SlurmdSpoolDir={root / 'spool'}", f"SlurmctldPidFile={root / 'slurmctld.pid'}",
            f"SlurmdPidFile={root / 'slurmd.pid'}", f"SlurmctldLogFile={root / 'log/slurmctld.log'}",
            f"SlurmdLogFile={root / 'log/slurmd.log'}",
            f"NodeName={host} NodeAddr=127.0.0.1 CPUs={os.cpu_count() or 1} RealMemory=1000 State=UNKNOWN",
            "PartitionName=debug Nodes=ALL Default=YES MaxTime=INFINITE State=UP", ""]))
        env = dict(os.environ, SLURM_CONF=str(conf))
        subprocess.run(["slurmctld", "-c"], env=env, check=True, capture_output=True)
        pids.append(_wait_file(root / "slurmctld.pid"))
        subprocess.run(["slurmd"], env=env, check=True, capture_output=True)
        pids.append(_wait_file(root / "slurmd.pid"))
        t0 = time.monotonic()
        while subprocess.run(["sinfo", "-h", "-n", host, "-o", "%t"], env=env, capture_output=True,
                             text=True).stdout.strip() != "idle":
            if time.monotonic() - t0 > 30:
                raise RuntimeError("slurmd did not become idle:\n" + (root / "log/slurmd.log").read_text()[-2000:])
            time.sleep(0.2)
        yield Cluster(env=env, root=root)
    finally:
        for pid in reversed(pids):
            _stop(pid)
        shutil.rmtree(root, ignore_errors=True)


@pytest.mark.slow
def test_job_array_on_real_slurm(cluster, tmp_path) -> None:
    # two stand-in cases (their Allrun records NP): one array task per case, NP = --ntasks = 2,
    # a failing task marked failed without stopping the other, and a resubmission that skips the done case
    out = sweep(tmp_path / "sw", {"ntasks": 2, "time_limit_min": 5})
    standin(out, fail=("c_v11",))
    job = cluster.submit(out / "submit_slurm.sh")
    codes = cluster.wait(job, timeout_s=120)
    assert codes == {"0": 0, "1": 3}, codes
    a, b = (out / "cases" / n / "openfoam" for n in ("c_v10", "c_v11"))
    assert (a / "np.txt").read_text().strip() == "2" and (a / "task.txt").read_text().strip() == "0"
    assert json.loads((a / "csm_status.json").read_text())["status"] == "done"
    assert json.loads((b / "csm_status.json").read_text())["status"] == "failed"
    assert len(list((out / "logs").glob("openfoam_*.out"))) == 2
    (b / "fail_me").unlink()
    (a / "np.txt").unlink()
    codes = cluster.wait(cluster.submit(out / "submit_slurm.sh"), timeout_s=120)
    assert codes == {"0": 0, "1": 0}
    assert not (a / "np.txt").exists()  # done before: not run again
    assert json.loads((b / "csm_status.json").read_text())["status"] == "done"


@pytest.mark.slow
@pytest.mark.openfoam
def test_real_cases_on_real_slurm(cluster, tmp_path) -> None:
    # the 2 coarse CI cases, 5 iterations, each MPI-parallel on its 2-task allocation (decomposePar +
    # mpirun inside the allocation); the array runs them one after the other on 2 cores
    require_openfoam()
    from cfdsetup.collect import collect

    out = sweep(tmp_path / "sw", {"ntasks": 2, "time_limit_min": 10})
    codes = cluster.wait(cluster.submit(out / "submit_slurm.sh"), timeout_s=300)
    for n in ("c_v10", "c_v11"):
        case = out / "cases" / n / "openfoam"
        assert json.loads((case / "csm_status.json").read_text())["status"] == "done", \
            (case / "log.Allrun").read_text()[-2000:]
        assert (case / "log.decomposePar").is_file() and (case / "log.reconstructPar").is_file()
    assert codes == {"0": 0, "1": 0}
    df = collect(out, plots=False).aeromap
    assert len(df) == 2 and df[["cla_m2", "cda_m2", "side_area_m2", "balance_front"]].notna().all().all()
