"""csm sweep / csm run: nothing a user has is lost, stale cases impossible, runs only csm's cases (issue 16)."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from cfdsetup.sweep import SweepSpec, build_sweep
from cfdsetup.sweep import fingerprint as sw_spec
from vehdyn.cli import main, run_guarded
from vehdyn.errors import ConfigError, DataError

from .conftest import CASES, ROOT

OVERRIDES = {"mesh": {"preset": "coarse"}, "solvers": ["openfoam"], "openfoam": {"iterations": 5}}


def spec(speeds: list[float], iterations: int = 5) -> SweepSpec:
    over = dict(OVERRIDES, openfoam={"iterations": iterations})
    return SweepSpec.from_mapping({"name": "t", "base": str(CASES / "skidpad.yaml"), "overrides": over,
                                   "points": {"grid": {"speed_m_s": speeds}}, "straight_reference": False,
                                   "previews": False}, CASES)


def tree(root: Path) -> dict[str, bytes]:
    return {p.relative_to(root).as_posix(): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


def add_results(case: Path) -> Path:
    """What a solver run leaves in a case: a log and a time folder."""
    (case / "openfoam" / "5").mkdir()
    (case / "openfoam" / "5" / "U").write_text("hours of CFD")
    (case / "openfoam" / "log.simpleFoam").write_text("Time = 5\n")
    return case / "openfoam" / "5" / "U"


# ----------------------------------------------------------------------------------------------
# a folder csm did not make is never touched
# ----------------------------------------------------------------------------------------------

def test_sweep_into_a_users_folder_is_refused(tmp_path: Path) -> None:
    out = tmp_path / "mine"
    for i in range(5):  # the reproducer: user folders under cases/ and the user's own sweep.json
        (out / "cases" / f"run{i}").mkdir(parents=True)
        for j in range(5):
            (out / "cases" / f"run{i}" / f"f{j}.txt").write_text("user data")
    (out / "sweep.json").write_text('{"mine": true}')
    before = tree(out)
    with pytest.raises(ConfigError, match="not a sweep folder csm made"):
        build_sweep(spec([10.0]), out, prune=True, force=True)
    assert tree(out) == before


def test_sweep_into_a_case_folder_or_a_file_is_refused(tmp_path: Path) -> None:
    f = tmp_path / "file"
    f.write_text("x")
    with pytest.raises(ConfigError, match="regular file"):
        build_sweep(spec([10.0]), f)
    build_sweep(spec([10.0]), tmp_path / "s")
    with pytest.raises(ConfigError, match="case folder, not a sweep folder"):
        build_sweep(spec([10.0]), tmp_path / "s" / "cases" / "c_v10")


def test_users_folders_and_hidden_files_in_cases_survive_prune(tmp_path: Path, caplog, monkeypatch) -> None:
    import logging

    monkeypatch.setattr(logging.getLogger("cfdsetup"), "propagate", True)  # a CLI test before may have cut it
    caplog.set_level(logging.WARNING, logger="cfdsetup")
    out = tmp_path / "s"
    build_sweep(spec([10.0, 11.0]), out)
    (out / "cases" / ".notes").write_text("my notes")
    (out / "cases" / "my_run").mkdir()
    (out / "cases" / "my_run" / "a.txt").write_text("mine")
    rep = build_sweep(spec([10.0]), out, prune=True, force=True)
    assert rep.pruned == ("c_v11",) and not (out / "cases" / "c_v11").exists()
    assert (out / "cases" / ".notes").read_text() == "my notes"
    assert (out / "cases" / "my_run" / "a.txt").read_text() == "mine"
    assert "not written by csm" in caplog.text


# ----------------------------------------------------------------------------------------------
# solver results are never deleted without --discard-results
# ----------------------------------------------------------------------------------------------

@pytest.mark.parametrize("how", ["rebuild", "force"])
def test_rebuild_keeps_results_aside(tmp_path: Path, how: str) -> None:
    out = tmp_path / "s"
    build_sweep(spec([10.0]), out)
    res = add_results(out / "cases" / "c_v10")
    rep = (build_sweep(spec([10.0], iterations=7), out) if how == "rebuild"  # iterations 5 -> 7: a changed point
           else build_sweep(spec([10.0]), out, force=True))
    assert rep.built == ("c_v10",) and rep.kept_results == ("superseded/c_v10.1",)
    kept = out / "superseded" / "c_v10.1"
    assert (kept / res.relative_to(out / "cases" / "c_v10")).read_text() == "hours of CFD"
    assert not (out / "cases" / "c_v10" / "openfoam" / "log.simpleFoam").exists()  # the new case is clean


def test_discard_results_is_the_explicit_way_to_delete(tmp_path: Path) -> None:
    out = tmp_path / "s"
    build_sweep(spec([10.0]), out)
    add_results(out / "cases" / "c_v10")
    rep = build_sweep(spec([10.0]), out, force=True, discard_results=True)
    assert rep.built == ("c_v10",) and rep.kept_results == () and not (out / "superseded").exists()


def test_prune_keeps_a_stale_case_with_results(tmp_path: Path) -> None:
    out = tmp_path / "s"
    build_sweep(spec([10.0, 11.0]), out)
    res = add_results(out / "cases" / "c_v11")
    rep = build_sweep(spec([10.0]), out, prune=True)
    assert rep.pruned == () and res.read_text() == "hours of CFD"
    rep = build_sweep(spec([10.0]), out, prune=True, discard_results=True)
    assert rep.pruned == ("c_v11",) and not (out / "cases" / "c_v11").exists()


def test_a_users_folder_named_like_a_point_is_refused(tmp_path: Path) -> None:
    out = tmp_path / "s"
    build_sweep(spec([10.0]), out)
    (out / "cases" / "c_v11").mkdir()
    (out / "cases" / "c_v11" / "mine.txt").write_text("mine")
    with pytest.raises(ConfigError, match="c_v11"):
        build_sweep(spec([10.0, 11.0]), out)
    assert (out / "cases" / "c_v11" / "mine.txt").read_text() == "mine"


def test_cli_sweep_reports_kept_results(tmp_path: Path, capsys) -> None:
    sp = tmp_path / "spec.yaml"
    sp.write_text(json.dumps({"name": "t", "base": str(CASES / "skidpad.yaml"), "overrides": OVERRIDES,
                              "points": {"grid": {"speed_m_s": [10.0]}}, "straight_reference": False,
                              "previews": False}))
    out = tmp_path / "s"
    assert main(["sweep", str(sp), "-o", str(out), "--no-progress"]) == 0
    add_results(out / "cases" / "c_v10")
    assert main(["sweep", str(sp), "-o", str(out), "--no-progress", "--force"]) == 0
    assert "superseded/c_v10.1" in capsys.readouterr().out


# ----------------------------------------------------------------------------------------------
# writer fingerprint: every module the writer imports
# ----------------------------------------------------------------------------------------------

def test_writer_modules_include_the_load_transfer_and_aero_models() -> None:
    mods = sw_spec.writer_modules()
    # the two modules the hand-kept list missed (a load-transfer change moved the steer 9.970 -> 7.618 deg)
    assert {"vehdyn.chassis", "vehdyn.aeromap", "vehdyn.steady", "cfdsetup.openfoam", "cfdsetup.starccm"} <= set(mods)
    assert "vehdyn.lapsim.solver" not in mods  # the lap simulator does not write cases


@pytest.mark.parametrize("module", ["vehdyn/chassis.py", "vehdyn/aeromap.py", "cfdsetup/starccm.py"])
def test_fingerprint_changes_with_a_module_the_old_list_missed(tmp_path: Path, module: str) -> None:
    src = tmp_path / "src"
    for pkg in ("vehdyn", "cfdsetup", "ttc_fit"):
        shutil.copytree(ROOT / pkg, src / pkg, ignore=shutil.ignore_patterns("__pycache__"))
    tdir = ROOT / "templates"
    before = sw_spec._fingerprint(sw_spec.writer_modules(src), tdir)
    with (src / module).open("a") as fh:
        fh.write("\n# a changed model\n")
    assert sw_spec._fingerprint(sw_spec.writer_modules(src), tdir) != before


# ----------------------------------------------------------------------------------------------
# csm run: only csm's cases, a validated timeout
# ----------------------------------------------------------------------------------------------

def _sweep_with_csv(tmp_path: Path, case_dir: str) -> Path:
    out = tmp_path / "s"
    build_sweep(spec([10.0]), out)
    evil = tmp_path / "x" / "openfoam"
    evil.mkdir(parents=True)
    (evil / "Allrun").write_text("touch ran\n")
    text = (out / "sweep.csv").read_text().replace("cases/c_v10", case_dir)
    (out / "sweep.csv").write_text(text)
    return out


@pytest.mark.parametrize("case_dir", ["../x", str(Path("/tmp") / "x"), "cases/../../x"])
def test_run_refuses_a_case_dir_outside_the_sweep(tmp_path: Path, case_dir: str, capsys) -> None:
    out = _sweep_with_csv(tmp_path, case_dir)
    capsys.readouterr()  # the build's own warnings (ground clearance of the demo car) are not the run's
    assert main(["run", str(out), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "case_dir" in err and err.count("\n") == 1
    assert not (tmp_path / "x" / "openfoam" / "ran").exists()
    from cfdsetup.sweep.run import built_cases

    with pytest.raises(DataError):
        built_cases(out)


@pytest.mark.parametrize("value", ["-5", "0", "nan", "inf"])
def test_run_refuses_a_bad_timeout_before_anything(tmp_path: Path, value: str, capsys) -> None:
    out = tmp_path / "s"
    build_sweep(spec([10.0]), out)
    before = tree(out)
    assert main(["run", str(out), "--timeout-s", value, "--no-progress"]) == 2
    assert "--timeout-s" in capsys.readouterr().err
    assert tree(out) == before  # nothing written, no case marked


# ----------------------------------------------------------------------------------------------
# Ctrl-C early in csm sweep; Windows-importable sweep modules
# ----------------------------------------------------------------------------------------------

def test_ctrl_c_swallowed_by_a_library_still_stops_the_sweep(tmp_path: Path) -> None:
    out = tmp_path / "s"

    def go() -> int:
        try:  # what trimesh's optional imports do with a Ctrl-C that arrives meanwhile
            os.kill(os.getpid(), signal.SIGINT)
        except BaseException:  # noqa: S110 - the library's swallowing, reproduced
            pass
        build_sweep(spec([9.0, 10.0, 11.0]), out)
        return 0

    assert run_guarded(go) == 130
    assert not (out / "cases").exists() or not list((out / "cases").iterdir())
    from vehdyn import interrupt

    assert not interrupt.requested()  # forgotten with the command: the next one is not interrupted
    build_sweep(spec([10.0]), out)


def test_sweep_modules_import_without_fcntl() -> None:
    code = ("import sys; sys.modules['fcntl'] = None\n"  # as on Windows: import fcntl raises ImportError
            "import cfdsetup.sweep, cfdsetup.collect, cfdsetup.slurm, cfdsetup.sweep_cli\nprint('ok')")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert r.returncode == 0 and r.stdout.strip() == "ok", r.stderr[-1500:]


# ----------------------------------------------------------------------------------------------
# csm run on a case stopped mid-solve: refused, or carried on with --continue
# ----------------------------------------------------------------------------------------------

def test_run_refuses_a_stopped_case_and_continues_it_when_asked(tmp_path: Path, monkeypatch, capsys) -> None:
    import cfdsetup.run as run_mod

    monkeypatch.setattr(run_mod, "openfoam_available", lambda: True)
    monkeypatch.delenv("CSM_OVERWRITE", raising=False)
    out = tmp_path / "s"
    build_sweep(spec([10.0, 11.0]), out)
    for n in ("c_v10", "c_v11"):  # stand-ins for the cases' Allrun: record the arguments, finish
        (out / "cases" / n / "openfoam" / "Allrun").write_text('echo "$*" >> args\ntouch csm_done\n')
    u = add_results(out / "cases" / "c_v10")  # c_v10 was stopped mid-solve (a timeout, a Ctrl-C)
    capsys.readouterr()
    assert main(["run", str(out), "--no-progress"]) == 1
    text = capsys.readouterr().out
    assert "c_v10: failed" in text and "already has solver results (5)" in text and "continue" in text
    assert not (out / "cases" / "c_v10" / "openfoam" / "args").exists() and u.read_text() == "hours of CFD"
    assert (out / "cases" / "c_v11" / "openfoam" / "args").read_text() == "1\n"  # a fresh case runs afresh
    assert main(["run", str(out), "--continue", "--end", "900", "--no-progress"]) == 0
    assert (out / "cases" / "c_v10" / "openfoam" / "args").read_text() == "1 continue 900\n"
    assert (out / "cases" / "c_v11" / "openfoam" / "args").read_text() == "1\n"  # done: skipped
    assert u.read_text() == "hours of CFD"
    capsys.readouterr()
    assert main(["run", str(out), "--end", "900", "--no-progress"]) == 2
    assert "--end = 900" in capsys.readouterr().err
