"""Locate csm's bundled data (templates/, cases/) whether run from a checkout or installed.

In a checkout they are the repository's ``templates/`` and ``cases/``; an installed csm ships them
as the data packages ``csm_templates`` and ``csm_cases`` (see pyproject.toml).
"""

from __future__ import annotations

import importlib.util
from pathlib import Path


def _find(package: str, folder: str) -> Path:
    # A location must hold something: `pip install .` then `pip install -e .` in one environment leaves an
    # empty csm_templates/ in site-packages, which Python imports as a namespace package ahead of the
    # editable install's finder; taking it gave "blockMeshDict.j2 not found" in every case written.
    spec = importlib.util.find_spec(package)
    if spec is not None and spec.submodule_search_locations:
        for loc in spec.submodule_search_locations:
            p = Path(loc)
            if p.is_dir() and any(c.name != "__pycache__" for c in p.iterdir()):
                return p
    return Path(__file__).resolve().parent.parent / folder


def templates_dir() -> Path:
    """Folder of the solver-file templates."""
    return _find("csm_templates", "templates")


def cases_dir() -> Path:
    """Folder of the bundled cases (vehicles, tyres, demo YAMLs)."""
    return _find("csm_cases", "cases")
