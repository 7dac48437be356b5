"""The issue-16 reproducers through the ``csm`` command: one line on stderr, exit 2, nothing written.

Each parametrised case is one reproducer of the fuzzing round (bad -o, --force over what csm did
not write, binary / non-UTF-8 inputs, unbounded tyre-synth options, corrupt sweep folders), or one
implausible-but-valid input that must be warned (two-wheel pose, both axles saturated).
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path

import pytest
import yaml

from vehdyn.cli import main

from .conftest import CASES

VEH = CASES / "vehicles" / "ets_table1.yaml"


def case_yaml(tmp: Path, **op: float) -> Path:
    raw = yaml.safe_load((CASES / "skidpad.yaml").read_text())
    raw["vehicle"] = str(VEH)
    raw["operating_point"].update(op)
    p = tmp / "in" / "case.yaml"
    p.parent.mkdir(exist_ok=True)
    p.write_text(yaml.safe_dump(raw))
    return p


def lap_yaml(tmp: Path) -> Path:
    p = tmp / "in" / "lap.yaml"
    p.parent.mkdir(exist_ok=True)
    p.write_text(f"vehicle: {VEH}\nmodel: {{step_m: 1.0, speed_max_m_s: 30.0}}\nevents:\n  skidpad: {{radius_m: 9.125}}\n")
    return p


def run_case(tmp: Path, out: Path, *extra: str) -> int:
    return main(["case", str(case_yaml(tmp)), "-o", str(out), "--solver", "openfoam", "--no-preview",
                 "--preset", "coarse", *extra])


def run_lap(tmp: Path, out: Path, *extra: str) -> int:
    return main(["lap", str(lap_yaml(tmp)), "-o", str(out), "--no-plots", *extra])


COMMANDS: dict[str, Callable[..., int]] = {"case": run_case, "lap": run_lap}


def one_line_error(capsys: pytest.CaptureFixture[str], *words: str) -> str:
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if ln.startswith("csm: error:")]
    assert len(lines) == 1 and "Traceback" not in err, err
    for w in words:
        assert w in lines[0], lines[0]
    return lines[0]


def snapshot(root: Path) -> dict[str, bytes]:
    return {p.relative_to(root).as_posix(): (p.read_bytes() if p.is_file() else b"<dir>")
            for p in sorted(root.rglob("*")) if not p.is_symlink()}


# ----------------------------------------------------------------------------------------------
# -o that cannot be written
# ----------------------------------------------------------------------------------------------

def _below_file(tmp: Path) -> Path:
    (tmp / "f").write_text("x")
    return tmp / "f" / "out"


def _too_long(tmp: Path) -> Path:
    return tmp / ("o" * 300)


def _dangling_link(tmp: Path) -> Path:
    (tmp / "link").symlink_to(tmp / "missing")
    return tmp / "link"


@pytest.mark.parametrize("cmd", list(COMMANDS))
@pytest.mark.parametrize("make,force", [(_below_file, False), (_too_long, False), (_dangling_link, False),
                                        (_dangling_link, True)],
                         ids=["below_regular_file", "too_long", "dangling_link", "dangling_link_force"])
def test_unwritable_output(tmp_path: Path, capsys, cmd: str, make, force: bool) -> None:
    out = make(tmp_path)
    before = snapshot(tmp_path)
    assert COMMANDS[cmd](tmp_path, out, *(["--force"] if force else [])) == 2
    one_line_error(capsys, str(out.name)[:20])
    after = snapshot(tmp_path)
    assert {k: v for k, v in after.items() if not k.startswith("in")} == \
        {k: v for k, v in before.items() if not k.startswith("in")}  # nothing written beside the inputs


# ----------------------------------------------------------------------------------------------
# --force replaces a csm output of the same command, refuses everything else
# ----------------------------------------------------------------------------------------------

def _regular_file(tmp: Path, cmd: str) -> Path:
    (tmp / "o").write_text("user data")
    return tmp / "o"


def _user_folder(tmp: Path, cmd: str) -> Path:
    (tmp / "o").mkdir()
    (tmp / "o" / "thesis.tex").write_text("user data")
    return tmp / "o"


def _input_folder(tmp: Path, cmd: str) -> Path:
    (case_yaml if cmd == "case" else lap_yaml)(tmp)
    return tmp / "in"  # -o the folder that holds the input YAML itself


def _cwd(tmp: Path, cmd: str) -> Path:
    os.chdir(tmp)
    (tmp / "mine.txt").write_text("user data")
    return Path(".")


def _other_command(tmp: Path, cmd: str) -> Path:
    other = "lap" if cmd == "case" else "case"
    assert COMMANDS[other](tmp, tmp / "o") == 0
    return tmp / "o"


def _with_results(tmp: Path, cmd: str) -> Path:
    assert COMMANDS[cmd](tmp, tmp / "o") == 0
    (tmp / "o" / "log.simpleFoam").write_text("hours of CFD")
    return tmp / "o"


@pytest.mark.parametrize("cmd", list(COMMANDS))
@pytest.mark.parametrize("make", [_regular_file, _user_folder, _input_folder, _cwd, _other_command, _with_results],
                         ids=lambda f: f.__name__.strip("_"))
def test_force_refuses_what_is_not_this_commands_output(tmp_path: Path, capsys, monkeypatch, cmd: str, make) -> None:
    monkeypatch.chdir(tmp_path)
    out = make(tmp_path, cmd)
    (case_yaml if cmd == "case" else lap_yaml)(tmp_path)  # the input exists before the snapshot
    capsys.readouterr()
    before = snapshot(tmp_path)
    assert COMMANDS[cmd](tmp_path, out, "--force") == 2
    one_line_error(capsys)
    assert snapshot(tmp_path) == before


@pytest.mark.parametrize("cmd", list(COMMANDS))
def test_force_replaces_this_commands_output(tmp_path: Path, cmd: str) -> None:
    out = tmp_path / "o"
    assert COMMANDS[cmd](tmp_path, out) == 0
    assert COMMANDS[cmd](tmp_path, out) == 2  # exists, no --force
    assert COMMANDS[cmd](tmp_path, out, "--force") == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["in", "o"]  # no temporary folder left


# ----------------------------------------------------------------------------------------------
# binary and non-UTF-8 inputs to every YAML reader
# ----------------------------------------------------------------------------------------------

BAD_FILES = {"binary": b"\x7fELF\x02\x01\x01\x00" + bytes(range(256)), "latin1": "name: K\xf6ln\n".encode("latin-1")}


@pytest.mark.parametrize("kind", list(BAD_FILES))
@pytest.mark.parametrize("argv", [["solve", "{f}"], ["corner-speed", "{f}", "--radius-m", "9"], ["case", "{f}", "-o", "{o}"],
                                  ["sweep", "{f}", "-o", "{o}"], ["lap", "{f}"], ["tyre-synth", "-o", "{o}", "--tir", "{f}"]],
                         ids=lambda a: a[0])
def test_binary_input_one_line(tmp_path: Path, capsys, kind: str, argv: list[str]) -> None:
    f = tmp_path / "in.yaml"
    f.write_bytes(BAD_FILES[kind])
    out = tmp_path / "out"
    assert main([a.format(f=f, o=out) for a in argv]) == 2
    one_line_error(capsys)
    assert not out.exists() or not any(out.iterdir())


# ----------------------------------------------------------------------------------------------
# bounded work and corrupt folders
# ----------------------------------------------------------------------------------------------

@pytest.mark.parametrize("args,flag", [(["--seed", "-1"], "--seed"), (["--dropouts", "1000000"], "--dropouts"),
                                       (["--sweep-rate-deg-s", "0.001"], "--sweep-rate-deg-s"),
                                       (["--sweep-rate-deg-s", "nan"], "--sweep-rate-deg-s"),
                                       (["--sample-rate-hz", "1e9"], "--sample-rate-hz")],
                         ids=["seed_-1", "dropouts_1e6", "sweep_rate_0.001", "sweep_rate_nan", "sample_rate_1e9"])
def test_tyre_synth_bounded(tmp_path: Path, capsys, args: list[str], flag: str) -> None:
    out = tmp_path / "out"
    assert main(["tyre-synth", "-o", str(out), *args]) == 2
    one_line_error(capsys, flag)
    assert not out.exists()


def _sweep(tmp: Path) -> Path:
    spec = tmp / "spec.yaml"
    spec.write_text(yaml.safe_dump({"name": "t", "base": str(CASES / "skidpad.yaml"), "straight_reference": False,
                                    "overrides": {"mesh": {"preset": "coarse"}, "solvers": ["openfoam"]},
                                    "points": {"grid": {"speed_m_s": [10.0]}}}))
    assert main(["sweep", str(spec), "-o", str(tmp / "s"), "--no-progress"]) == 0
    return tmp / "s"


CORRUPT = {
    "binary_csv": lambda s: (s / "sweep.csv").write_bytes(b"\xff\xfe\x00garbage"),
    "empty_csv": lambda s: (s / "sweep.csv").write_text(""),
    "no_columns": lambda s: (s / "sweep.csv").write_text("a,b\n1,2\n"),
    "long_rows": lambda s: (s / "sweep.csv").write_text(_long_rows((s / "sweep.csv").read_text())),
    "no_csv": lambda s: (s / "sweep.csv").unlink(),
    "case_dir_escapes": lambda s: (s / "sweep.csv").write_text((s / "sweep.csv").read_text().replace("cases/", "../")),
}


def _long_rows(text: str) -> str:
    head, *rows = text.splitlines()
    return "\n".join([head] + [r + ",x,y" for r in rows]) + "\n"


@pytest.mark.parametrize("key", list(CORRUPT))
def test_run_on_a_corrupt_sweep_folder(tmp_path: Path, capsys, monkeypatch, key: str) -> None:
    import cfdsetup.run as run_mod

    monkeypatch.setattr(run_mod, "openfoam_available", lambda: True)
    s = _sweep(tmp_path)
    (s / "cases" / "c_v10" / "openfoam" / "Allrun").write_text("touch ran\n")  # never a real solver here
    CORRUPT[key](s)
    capsys.readouterr()
    rc = main(["run", str(s), "--no-progress"])
    err = capsys.readouterr().err
    assert "Traceback" not in err, err
    if key == "empty_csv":  # no row: no case to run, nothing done
        assert rc == 0
    else:
        assert rc == 2 and err.count("csm: error:") == 1, err
    assert not (s / "cases" / "c_v10" / "openfoam" / "ran").exists()


# ----------------------------------------------------------------------------------------------
# implausible but valid: warned
# ----------------------------------------------------------------------------------------------

def test_two_wheel_pose_is_warned(tmp_path: Path, capsys) -> None:
    veh = yaml.safe_load(VEH.read_text())
    veh["cg_height_m"] = 2.0
    veh["tyre"]["file"] = str((VEH.parent / veh["tyre"]["file"]).resolve())
    (tmp_path / "veh.yaml").write_text(yaml.safe_dump(veh))
    raw = yaml.safe_load((CASES / "skidpad.yaml").read_text())
    raw["vehicle"] = str(tmp_path / "veh.yaml")
    raw["operating_point"]["load_model"] = "four_wheel"
    (tmp_path / "c.yaml").write_text(yaml.safe_dump(raw))
    assert main(["solve", str(tmp_path / "c.yaml")]) == 0
    assert "two-wheel pose" in capsys.readouterr().err


def test_both_axles_saturated_case_is_warned(tmp_path: Path, capsys) -> None:
    p = case_yaml(tmp_path, speed_m_s=12.0)  # 1.81 G on the skidpad: above both axles' capacity, under the cap
    assert main(["case", str(p), "-o", str(tmp_path / "o"), "--solver", "openfoam", "--no-preview",
                 "--preset", "coarse"]) == 0
    err = capsys.readouterr().err
    assert err.count("both axles saturate") == 1, err  # once (prepare_case logged the solver's warnings again)
    # its straight twin poses no turn: the turn it borrows gap levels from is solved without its warnings
    assert main(["case", str(p), "-o", str(tmp_path / "t"), "--solver", "openfoam", "--no-preview",
                 "--preset", "coarse", "--straight"]) == 0
    assert "saturate" not in capsys.readouterr().err
    # ... but a twin posed as that turn is posed at the saturated state: it says so, once
    assert main(["case", str(p), "-o", str(tmp_path / "pt"), "--solver", "openfoam", "--no-preview",
                 "--preset", "coarse", "--pose-as-turn"]) == 0
    assert capsys.readouterr().err.count("both axles saturate") == 1


def test_folder_appearing_while_csm_case_writes_is_kept(tmp_path: Path, capsys, monkeypatch) -> None:
    # the reproducer: no --force, the user creates -o (with a file) while csm case writes; it said
    # "wrote X", rc 0, and the user's file was gone
    import cfdsetup.case as case_mod

    out = tmp_path / "o"
    real = case_mod.write_openfoam_case

    def racing(folder, inputs):
        written = real(folder, inputs)
        out.mkdir()
        (out / "mine.txt").write_text("keep me")
        return written

    monkeypatch.setattr(case_mod, "write_openfoam_case", racing)
    assert run_case(tmp_path, out) == 2
    one_line_error(capsys, "appeared")
    assert (out / "mine.txt").read_text() == "keep me" and sorted(p.name for p in out.iterdir()) == ["mine.txt"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["in", "o"]  # no temporary folder left


def test_solve_refuses_unknown_top_level_keys_of_a_case(tmp_path: Path, capsys) -> None:
    # csm case refuses them (cfdsetup's schema); csm solve reads the same file and now refuses them too
    raw = yaml.safe_load((CASES / "skidpad.yaml").read_text())
    raw["vehicle"] = str(CASES / "vehicles" / "ets_table1.yaml")
    raw["opertaing_notes"] = "typo"
    p = tmp_path / "case.yaml"
    p.write_text(yaml.safe_dump(raw), encoding="utf-8")
    assert main(["solve", str(p)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "opertaing_notes" in err[0]
    assert main(["solve", str(CASES / "skidpad.yaml")]) == 0  # the shipped case passes
