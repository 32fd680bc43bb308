"""The documentation in the repository stays true to the code."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import tiltbench

ROOT = Path(tiltbench.__file__).parent.parent


def test_parameters_doc_is_current():
    """docs/parameters.md is generated from the dataclasses; a changed default must show."""
    out = subprocess.run([sys.executable, str(ROOT / "docs" / "make_parameters.py"), "--check"],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, "run `python docs/make_parameters.py` " + out.stderr


def test_every_parameter_has_a_documented_source():
    text = (ROOT / "docs" / "parameters.md").read_text()
    rows = [r for r in text.splitlines() if r.startswith("| `")]
    assert len(rows) > 100
    empty = [r for r in rows if r.rstrip().endswith("|  |")]
    assert empty == []


def test_docstrings_cite_files_that_exist():
    """Every ``docs/…``, ``tiltbench/…``, ``benchmarks/…`` path a docstring cites exists."""
    missing = []
    for path in (ROOT / "tiltbench").rglob("*.py"):
        for m in re.finditer(r"``((?:docs|tiltbench|benchmarks|tests)/[\w/*-]+\.\w+)``",
                             path.read_text()):
            cited = m.group(1)
            if "*" in cited:
                if not list(ROOT.glob(cited)):
                    missing.append(f"{path.name}: {cited}")
            elif not (ROOT / cited).exists():
                missing.append(f"{path.name}: {cited}")
        assert "DESIGN" not in path.read_text() and "PARAMETERS.md" not in path.read_text()
    assert missing == []
