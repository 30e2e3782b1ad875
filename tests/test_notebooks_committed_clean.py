"""Lessons are committed without outputs, start with what the student will learn, and are all in the README."""

import json
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = sorted((ROOT / "notebooks").glob("*.ipynb"))


def test_the_course_has_lessons_00_to_08():
    assert [p.name[:2] for p in NOTEBOOKS] == [f"{i:02d}" for i in range(9)]


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_notebook_is_clean_and_introduces_itself(path):
    nb = json.loads(path.read_text())
    code = [c for c in nb["cells"] if c["cell_type"] == "code"]
    assert all(not c["outputs"] and c["execution_count"] is None for c in code), "strip the outputs before committing"
    first = "".join(nb["cells"][0]["source"])
    assert "What you will learn" in first
    assert nb["cells"][-1]["cell_type"] == "code", "end with a cell the student can run to check themselves"
    assert path.stem in (ROOT / "README.md").read_text()
