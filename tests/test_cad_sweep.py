"""``direction`` as a sweep variable: left and right turns of one car in one sweep (grid or table)."""

from __future__ import annotations

import csv
import json

import pytest

from cfdsetup.sweep import build_sweep
from vehdyn.errors import ConfigError, GeometryError

from .test_sweep import spec


def test_direction_grid_builds_mirror_cases(tmp_path) -> None:
    s = spec({"grid": {"speed_m_s": [10.0], "direction": ["left", "right"]}})
    assert s.varied == ("speed_m_s", "direction")
    assert [p.name for p in s.points] == ["c_v10_left", "c_v10_right"]
    rep = build_sweep(s, tmp_path)
    assert sorted(rep.built) == ["c_v10_left", "c_v10_right"]
    man = {d: json.loads((tmp_path / "cases" / f"c_v10_{d}" / "manifest.json").read_text()) for d in ("left", "right")}
    # a right turn is the mirror image: the same |Omega| = V/R with the opposite sign, the CG on the other side
    assert man["left"]["omega_z_rad_s"] == pytest.approx(-man["right"]["omega_z_rad_s"], rel=1e-12)
    assert man["left"]["reference"]["point_m"][0] == pytest.approx(-man["right"]["reference"]["point_m"][0], rel=1e-12)
    # the inner wheels spin slower: FL/RL in a left turn, FR/RR in a right turn, with swapped values
    wl, wr = man["left"]["wheels"], man["right"]["wheels"]
    assert wl["wheel_FL"]["omega_rad_s"] == pytest.approx(wr["wheel_FR"]["omega_rad_s"], rel=1e-9)
    with (tmp_path / "sweep.csv").open() as fh:
        got = {r["name"]: r["direction"] for r in csv.DictReader(fh)}
    assert got == {"c_v10_left": "left", "c_v10_right": "right"}


def test_direction_in_a_table(tmp_path) -> None:
    (tmp_path / "p.csv").write_text("speed_m_s,direction\n10,right\n11,\n", encoding="utf-8")
    s = spec({"table": "p.csv"}, tmp_path)
    assert [(p.name, s.point_direction(p)) for p in s.points] == [("c_v10_right", "right"), ("c_v11", "left")]


def test_direction_bad_values_refused(tmp_path) -> None:
    with pytest.raises(ConfigError, match=r"^points\.grid\.direction = \['left', 'up'\]: must be one of left, right"):
        spec({"grid": {"direction": ["left", "up"]}})
    with pytest.raises(ConfigError, match=r"^points\.grid\.direction = \['left', 'left'\]: must be one of left, right \(each once\)"):
        spec({"grid": {"direction": ["left", "left"]}})
    with pytest.raises(ConfigError, match=r"^points\.lhs\.ranges\.direction: a turn direction is not a range"):
        spec({"lhs": {"samples": 2, "seed": 1, "ranges": {"direction": ["left", "right"]}}})
    (tmp_path / "p.csv").write_text("direction\nsideways\n", encoding="utf-8")
    with pytest.raises(ConfigError, match=r"^p\.csv line 2, column direction = 'sideways'"):
        spec({"table": "p.csv"}, tmp_path)


def test_cad_car_sweep_defaults_to_the_measured_ride_height(tmp_path) -> None:
    from cfdsetup.sweep import SweepSpec

    from .cad_car import RIDE_HEIGHT_M, team_case
    from .conftest import CASES

    base = team_case(tmp_path, repair=True)
    base["vehicle"] = str(CASES / "vehicles" / "ets_table1.yaml")
    s = SweepSpec.from_mapping({"name": "t", "base": base, "points": {"grid": {"speed_m_s": [10.0, 11.0]}},
                                "straight_reference": False}, tmp_path)
    # the team car's floor is at 30 mm in its CAD; no ride height declared: the points pose it there
    assert {(p.ride_height_front_m, p.ride_height_rear_m) for p in s.points} == {(RIDE_HEIGHT_M, RIDE_HEIGHT_M)}
    base["geometry"]["design_ride_height_front_m"] = 0.04
    with pytest.raises(GeometryError, match=r"^base case: geometry\.design_ride_height_front_m = 0\.04 m"):
        SweepSpec.from_mapping({"name": "t", "base": base, "points": {"grid": {"speed_m_s": [10.0]}}}, tmp_path)


def test_cad_car_references_posed_as_their_turns(tmp_path) -> None:
    # straight_reference: turn on a team-style CAD export (its own frame, parts, wheels; tests/cad_car.py), not the
    # demo car csm builds: every part of each posed reference tilts as its corner's does (the lab z components of a
    # part's axes, which a lab yaw leaves alone; the four wheels included)
    import numpy as np

    from cfdsetup.sweep import SweepSpec

    from .cad_car import team_case
    from .conftest import CASES

    base = team_case(tmp_path, repair=True)
    base["vehicle"] = str(CASES / "vehicles" / "ets_table1.yaml")
    base.update({"mesh": {"preset": "coarse"}, "solvers": ["openfoam"]})
    s = SweepSpec.from_mapping({"name": "t", "base": base, "points": {"grid": {"speed_m_s": [10.0, 11.0]}},
                                "straight_reference": "turn"}, tmp_path)
    rep = build_sweep(s, tmp_path / "sw")
    assert rep.built == ("c_v10", "c_v11", "t_v10", "t_v11")
    for v in ("v10", "v11"):
        mc, mt = (json.loads((tmp_path / "sw" / "cases" / f"{k}_{v}" / "manifest.json").read_text()) for k in "ct")
        assert mt["straight"] is True and mt["straight_pose"] == "turn" and set(mt["parts"]) == set(mc["parts"])
        for part in mc["parts"]:
            zc, zt = (np.asarray(m["parts"][part]["matrix"])[2, :3] for m in (mc, mt))
            assert zt == pytest.approx(zc, abs=1e-12), part
        roll = mt["straight_pose_state"]["roll_deg"]
        assert roll == mc["operating_point"]["roll_deg"] and abs(roll) > 0.1
