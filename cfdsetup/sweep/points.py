"""Sweep variables and point sources: the variables a point can set (ranges, units, name tokens), deterministic
case names, and the rows of a grid, a CSV table or a Latin hypercube (each value range-checked with its key named).

:mod:`cfdsetup.sweep.spec` turns the rows into points of a validated spec.
"""

from __future__ import annotations

import csv
import hashlib
import io
import itertools
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from vehdyn.config import as_float, check_keys, resolve_path
from vehdyn.errors import ConfigError, DataError

NAME_MAX = 64


@dataclass(frozen=True, slots=True)
class _Var:
    lo: float
    hi: float
    unit: str
    token: str  #: prefix in case names
    scale: float  #: name units per SI-or-edge unit (ride heights appear in mm in names)


#: the variables a sweep can set, in the order used for names and grids (units in the names)
VARIABLES: dict[str, _Var] = {
    "radius_m": _Var(0.5, 1e6, "m", "r", 1.0),
    "speed_m_s": _Var(0.1, 150.0, "m/s", "v", 1.0),
    "lateral_accel_g": _Var(0.001, 6.0, "G", "ay", 1.0),
    "ride_height_front_m": _Var(0.0, 0.3, "m", "hf", 1000.0),
    "ride_height_rear_m": _Var(0.0, 0.3, "m", "hr", 1000.0),
    "extra_yaw_deg": _Var(-45.0, 45.0, "deg", "yaw", 1.0),
    "extra_roll_deg": _Var(-15.0, 15.0, "deg", "roll", 1.0),
    "extra_steer_deg": _Var(-30.0, 30.0, "deg", "steer", 1.0),
    # fan speed / rated speed of every role: fan part (0 = off), e.g. cooling flow with and without the fan
    "fan_speed_fraction": _Var(0.0, 1.5, "-", "fan", 1.0),
}
NAME_DECIMALS = 4  #: every point value is rounded to 4 decimals in its name's unit, so the name is the value
#: the turn direction, a categorical sweep variable (grid and table; its name token is the word)
DIRECTIONS = ("left", "right")


def quantize(var: str, value: float) -> float:
    """Round *value* to the resolution of its case-name token (4 decimals in the name's unit)."""
    s = VARIABLES[var].scale
    return float(f"{round(value * s, NAME_DECIMALS) / s:.12g}")


def token(var: str, value: float) -> str:
    """Name token of one value: ``v11p5``, ``hf35`` (mm), ``yawm1p25`` (m = minus)."""
    v = VARIABLES[var]
    t = f"{round(value * v.scale, NAME_DECIMALS):.{NAME_DECIMALS}f}".rstrip("0").rstrip(".")
    if t in ("-0", ""):
        t = "0"
    return v.token + t.replace("-", "m").replace(".", "p")


def case_name(prefix: str, values: Mapping[str, Any]) -> str:
    """Deterministic case name from the values (variables in :data:`VARIABLES` order, then ``direction``).

    Names longer than 64 characters (a Java identifier and patch name downstream) keep their first
    55 characters and gain 8 hex digits of the full name's sha256.
    """
    parts = [prefix] + [token(k, values[k]) for k in VARIABLES if k in values]
    if values.get("direction") is not None:
        parts.append(str(values["direction"]))
    name = "_".join(parts)
    if len(name) > NAME_MAX:
        name = name[:55].rstrip("_") + "_" + hashlib.sha256(name.encode()).hexdigest()[:8]
    return name


def _check_var(k: Any, where: str) -> str:
    if k not in VARIABLES and k != "direction":
        raise ConfigError(f"{where}: unknown variable {k!r}; allowed: {', '.join(VARIABLES)}, direction")
    return str(k)


def _directions(spec: Any, where: str) -> list[str]:
    vals = spec if isinstance(spec, list) else [spec]
    if not vals or len(set(map(str, vals))) != len(vals) or any(x not in DIRECTIONS for x in vals):
        raise ConfigError(f"{where} = {spec!r}: must be one of {', '.join(DIRECTIONS)} (each once)")
    return [str(x) for x in vals]


def _value(var: str, x: Any, where: str) -> float:
    v = VARIABLES[var]
    return quantize(var, as_float(x, where, lo=v.lo, hi=v.hi, unit=v.unit))


def _values(var: str, spec: Any, where: str) -> list[float]:
    """A list of numbers, or {start, stop, num} (linspace) or {start, stop, step} (inclusive)."""
    if isinstance(spec, list):
        if not spec:
            raise ConfigError(f"{where}: empty list")
        vals = [_value(var, x, f"{where}[{i}]") for i, x in enumerate(spec)]
    elif isinstance(spec, Mapping):
        check_keys(spec, where, required=("start", "stop"), optional=("num", "step"))
        a = as_float(spec["start"], f"{where}.start")
        b = as_float(spec["stop"], f"{where}.stop")
        if ("num" in spec) == ("step" in spec):
            raise ConfigError(f"{where}: give exactly one of num (number of values) or step")
        if "num" in spec:
            n = spec["num"]
            if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= 10000:
                raise ConfigError(f"{where}.num = {n!r}: must be an integer in [1, 10000]")
            raw = list(np.linspace(a, b, n)) if n > 1 else [a]
        else:
            st = as_float(spec["step"], f"{where}.step", lo=0.0, lo_open=True)
            if b < a:
                raise ConfigError(f"{where}: stop {b:g} < start {a:g} with a positive step")
            n = int(math.floor((b - a) / st + 1e-9)) + 1
            if n > 10000:
                raise ConfigError(f"{where}: {n} values; at most 10000")
            raw = [a + i * st for i in range(n)]
        vals = [_value(var, float(x), where) for x in raw]
    else:
        vals = [_value(var, spec, where)]
    if len(set(vals)) != len(vals):
        raise ConfigError(f"{where}: repeated values after rounding to the name resolution ({sorted(vals)})")
    return vals


def grid_rows(g: Any) -> list[dict[str, Any]]:
    if not isinstance(g, Mapping) or not g:
        raise ConfigError("points.grid: must map sweep variables to values, e.g. {speed_m_s: [10, 12]}")
    axes: dict[str, list[Any]] = {}
    for k, v in g.items():
        name = _check_var(k, "points.grid")
        axes[name] = (_directions(v, "points.grid.direction") if name == "direction" else
                      _values(name, v, f"points.grid.{k}"))
    keys = [k for k in (*VARIABLES, "direction") if k in axes]
    n = math.prod(len(axes[k]) for k in keys)
    if n > 100000:
        raise ConfigError(f"points.grid: {n} points; at most 100000")
    return [dict(zip(keys, combo, strict=True)) for combo in itertools.product(*(axes[k] for k in keys))]


def table_rows(t: Any, spec_dir: Path) -> list[dict[str, Any]]:
    path = resolve_path(t, "points.table", spec_dir)
    try:
        text = path.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise DataError(f"points.table = {t!r}: cannot read ({exc})") from None
    reader = csv.DictReader(io.StringIO(text))
    cols = reader.fieldnames or []
    if not cols:
        raise DataError(f"{path}: no header row (columns must be sweep variables: {', '.join(VARIABLES)})")
    for c in cols:
        _check_var(c.strip(), f"{path.name} column")
    rows: list[dict[str, Any]] = []
    for i, r in enumerate(reader, start=2):
        row: dict[str, Any] = {}
        for c in cols:
            cell = (r.get(c) or "").strip()
            if cell == "":
                continue
            if c.strip() == "direction":
                row["direction"] = _directions(cell, f"{path.name} line {i}, column direction")[0]
                continue
            try:
                x = float(cell)
            except ValueError:
                raise DataError(f"{path.name} line {i}, column {c.strip()} = {cell!r}: not a number") from None
            row[c.strip()] = _value(c.strip(), x, f"{path.name} line {i}, column {c.strip()}")
        if row:
            rows.append(row)
    if not rows:
        raise DataError(f"{path}: no points")
    return rows


def lhs_rows(s: Any) -> list[dict[str, float]]:
    w = "points.lhs"
    check_keys(s, w, required=("samples", "seed", "ranges"))
    n, seed = s["samples"], s["seed"]
    if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= 100000:
        raise ConfigError(f"{w}.samples = {n!r}: must be an integer in [1, 100000]")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ConfigError(f"{w}.seed = {seed!r}: must be a non-negative integer (the design is reproducible)")
    rg = s["ranges"]
    if not isinstance(rg, Mapping) or not rg:
        raise ConfigError(f"{w}.ranges: must map sweep variables to [low, high]")
    keys = [k for k in VARIABLES if k in rg]
    for k in rg:
        if _check_var(k, f"{w}.ranges") == "direction":
            raise ConfigError(f"{w}.ranges.direction: a turn direction is not a range; sweep it in points.grid or a "
                              "points.table column")
    lo, hi = [], []
    for k in keys:
        r = rg[k]
        if not isinstance(r, list) or len(r) != 2:
            raise ConfigError(f"{w}.ranges.{k} = {r!r}: must be [low, high]")
        a, b = (_value(k, x, f"{w}.ranges.{k}") for x in r)
        if not b > a:
            raise ConfigError(f"{w}.ranges.{k} = {r!r}: high must exceed low")
        lo.append(a)
        hi.append(b)
    from scipy.stats import qmc

    gen = np.random.default_rng(seed)
    try:
        sampler = qmc.LatinHypercube(d=len(keys), rng=gen)
    except TypeError:  # scipy < 1.15
        sampler = qmc.LatinHypercube(d=len(keys), seed=gen)
    u = qmc.scale(sampler.random(n), lo, hi)
    return [{k: quantize(k, float(u[i, j])) for j, k in enumerate(keys)} for i in range(n)]
