"""Package list by discovery: every Python package under vehdyn/, cfdsetup/ and ttc_fit/ goes into the wheel.

pyproject.toml cannot combine ``packages.find`` with the two data packages mapped from other folders
(``csm_templates`` = templates/, ``csm_cases`` = cases/, see ``package-dir`` there), so the list is
computed here; everything else is declared in pyproject.toml.
"""

from pathlib import Path

from setuptools import find_packages, setup


def _data_packages(name: str, folder: str) -> list[str]:
    """*name* and one dotted name per sub-folder of *folder* (their files come in through package-data's
    ``**/*``; listing the sub-folders stops setuptools warning that they are importable but not packaged)."""
    root = Path(__file__).parent / folder
    subs = sorted(p.relative_to(root) for p in root.rglob("*") if p.is_dir() and p.name != "__pycache__")
    return [name] + [".".join((name, *s.parts)) for s in subs]


setup(packages=find_packages(include=["vehdyn", "vehdyn.*", "cfdsetup", "cfdsetup.*", "ttc_fit", "ttc_fit.*"])
      + _data_packages("csm_templates", "templates") + _data_packages("csm_cases", "cases"))
