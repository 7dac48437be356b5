"""The house rules of docs/architecture.md, checked on the source: no import cycle, the layering
``ttc_fit -> vehdyn <- cfdsetup``, modules of a readable size, lazy package surfaces.

The import graph is read from the source with :mod:`ast` (nothing is imported): every ``import``
statement counts, at module level, inside a function (a lazy import closes a cycle at run time
just as well) or under ``if TYPE_CHECKING:`` (a typing-only cycle is still two modules that need
each other to be read). ``from P import name`` points at the submodule ``P.name`` where one
exists, else at ``P``. Implicit imports of parent packages are not edges: Python runs a package's
``__init__`` before its submodules, so ``pkg.sub -> pkg`` is an edge only where ``pkg.sub`` names
``pkg`` itself. On the code before issue 12 this finds exactly the cycles the issue lists
(``sweep <-> slurm``, ``case <-> preview/starccm``, ``ttc_fit.pipeline <-> report``).
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("vehdyn", "cfdsetup", "ttc_fit")
MAX_LINES = 500  #: a module above this states in its docstring why it is one module ("Size: ...")

#: cycles owned by another issue's helper, still present on this branch; each entry is the set of
#: modules of one strongly connected component. The coordinator removes an entry once that work
#: is merged (the test then fails if the cycle comes back).
KNOWN_CYCLES: dict[frozenset[str], str] = {}

#: modules above MAX_LINES that another issue splits or trims; removed once that work is merged
KNOWN_LONG: dict[str, str] = {
    "vehdyn.tyre": "issue 15b (tyre I/O out of the physics module)",
    "vehdyn.steady": "issue 15b (grew past 500 lines with the aligning-moment report)",
    "vehdyn.lapsim.logs": "issue 17 (lapsim I/O)",
    "vehdyn.lapsim.envelope": "issue 17 (lapsim)",
    "vehdyn.lapsim.track": "issue 17 (cKDTree, track I/O)",
}


def _modules() -> dict[str, Path]:
    out = {}
    for pkg in PACKAGES:
        for p in sorted((ROOT / pkg).rglob("*.py")):
            parts = list(p.relative_to(ROOT).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            out[".".join(parts)] = p
    return out


MODULES = _modules()


def _imports(name: str, path: Path) -> set[str]:
    """Modules of the three packages that module *name* imports (any import statement, anywhere in it)."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    nodes = [n for n in ast.walk(tree) if isinstance(n, ast.Import | ast.ImportFrom)]
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    out: set[str] = set()
    for node in nodes:
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        else:
            if node.level:
                base = package.split(".")
                base = base[: len(base) - (node.level - 1)]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            targets = [f"{mod}.{a.name}" if f"{mod}.{a.name}" in MODULES else mod for a in node.names]
        for t in targets:
            while t and t not in MODULES and "." in t:  # import a.b.c of a non-module attribute path
                t = t.rpartition(".")[0]
            if t in MODULES and t != name:
                out.add(t)
    return out


def _graph() -> dict[str, set[str]]:
    return {m: _imports(m, p) for m, p in MODULES.items()}


def _cycles(graph: dict[str, set[str]]) -> list[frozenset[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    comps: list[frozenset[str]] = []
    counter = [0]
    sys.setrecursionlimit(max(10000, sys.getrecursionlimit()))

    def strong(v: str) -> None:
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                strong(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = set()
            while True:
                w = stack.pop()
                on.discard(w)
                comp.add(w)
                if w == v:
                    break
            if len(comp) > 1:
                comps.append(frozenset(comp))

    for v in sorted(graph):
        if v not in index:
            strong(v)
    return comps


def test_cycle_finder_on_synthetic_input(tmp_path) -> None:
    # the checker itself: a graph with one cycle and one chain; imports typed, lazy and relative
    g = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}, "e": set()}
    assert _cycles(g) == [frozenset({"a", "b", "c"})]
    src = tmp_path / "m.py"
    src.write_text("from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    import vehdyn.tyre\n"
                   "from .steady import solve\n\ndef f():\n    from vehdyn import chassis\n    import numpy\n")
    assert _imports("vehdyn.probe", src) == {"vehdyn.tyre", "vehdyn.steady", "vehdyn.chassis"}


def test_no_import_cycle() -> None:
    found = set(_cycles(_graph()))
    unexpected = [sorted(c) for c in found if c not in KNOWN_CYCLES]
    assert not unexpected, f"import cycles: {unexpected}"
    fixed = [f"{sorted(c)} ({why})" for c, why in KNOWN_CYCLES.items() if c not in found]
    assert not fixed, f"known cycles that are gone: remove them from KNOWN_CYCLES: {fixed}"


def test_layering_ttc_fit_to_vehdyn_from_cfdsetup() -> None:
    # every import, lazy or typing-only: vehdyn imports neither front end, the front ends not each other
    # (vehdyn.cli dispatches to them by name through importlib, which is no import statement)
    allowed = {"vehdyn": {"vehdyn"}, "ttc_fit": {"ttc_fit", "vehdyn"}, "cfdsetup": {"cfdsetup", "vehdyn"}}
    bad = []
    for m, p in MODULES.items():
        top = m.split(".")[0]
        for t in _imports(m, p):
            if t.split(".")[0] not in allowed[top]:
                bad.append(f"{m} -> {t}")
    assert not bad, bad


def test_module_size_or_reason() -> None:
    long = {}
    for m, p in MODULES.items():
        n = len(p.read_text(encoding="utf-8").splitlines())
        doc = ast.get_docstring(ast.parse(p.read_text(encoding="utf-8"))) or ""
        if n > MAX_LINES and "Size:" not in doc:
            long[m] = n
    unexpected = {m: n for m, n in long.items() if m not in KNOWN_LONG}
    assert not unexpected, f"modules over {MAX_LINES} lines without 'Size: <why>' in their docstring: {unexpected}"
    fixed = [m for m in KNOWN_LONG if m not in long]
    assert not fixed, f"known long modules now short (or with a reason): remove them from KNOWN_LONG: {fixed}"


def test_lazy_package_surfaces() -> None:
    import cfdsetup
    import ttc_fit
    import vehdyn

    for pkg in (vehdyn, ttc_fit, cfdsetup):
        assert set(pkg.__all__) - {"__version__"} == set(pkg._LAZY), pkg.__name__  # one list of names
        for n in pkg.__all__:
            assert getattr(pkg, n) is not None
    # import alone loads no numerics: csm --help stays fast
    code = ("import sys, vehdyn, ttc_fit, cfdsetup, vehdyn.cli; heavy = {'numpy', 'scipy', 'pandas', 'matplotlib'} & set(sys.modules);"
            "print(sorted(heavy))")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, timeout=60)
    assert r.returncode == 0 and r.stdout.strip() == "[]", r.stdout + r.stderr


@pytest.mark.parametrize("cmd", [["--help"], ["tyre-fit", "--help"], ["case", "--help"], ["solve", "--help"]])
def test_help_loads_no_numerics(cmd: list[str]) -> None:
    # the fast start of csm --help and csm tyre-fit --help (timed in benchmarks/bench_startup.py) rests on this
    code = ("import sys; from vehdyn.cli import main\ntry:\n    main(sys.argv[1:])\nexcept SystemExit:\n    pass\n"
            "heavy = {'numpy', 'scipy', 'pandas', 'matplotlib', 'trimesh'} & set(sys.modules)\n"
            "print('HEAVY', sorted(heavy), file=sys.stderr)")
    r = subprocess.run([sys.executable, "-c", code, *cmd], capture_output=True, text=True, cwd=ROOT, timeout=60)
    assert "HEAVY []" in r.stderr, r.stderr[-2000:]


def test_architecture_doc_names_every_module() -> None:
    # docs/architecture.md is the map of the house: a module it does not name is a room nobody finds
    import re

    doc = (ROOT / "docs" / "architecture.md").read_text(encoding="utf-8")
    words = set(re.findall(r"[A-Za-z_][A-Za-z0-9_]*", doc))
    missing = [m for m in MODULES if m.rpartition(".")[2] not in words]
    assert not missing, f"docs/architecture.md does not name: {missing}"



def test_bundled_data_found_past_an_empty_leftover_folder(tmp_path, monkeypatch) -> None:
    # `pip install .` then `pip install -e ".[test]"` in one venv left an empty csm_templates/ in site-packages;
    # Python imports it as a namespace package ahead of the editable finder, and csm took it for the templates
    # (every case write failed: "blockMeshDict.j2 not found"; 61 failed + 48 errors in the fast suite, session 19)
    import importlib
    import sys

    from vehdyn.resources import cases_dir, templates_dir

    for name in ("csm_templates", "csm_cases"):
        (tmp_path / name / "__pycache__").mkdir(parents=True)
        monkeypatch.delitem(sys.modules, name, raising=False)
    monkeypatch.syspath_prepend(str(tmp_path))
    importlib.invalidate_caches()
    assert (templates_dir() / "openfoam" / "blockMeshDict.j2").is_file(), templates_dir()
    assert (cases_dir() / "skidpad.yaml").is_file(), cases_dir()
