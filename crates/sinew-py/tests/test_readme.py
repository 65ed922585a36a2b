"""The README's Python example and the package docstring's example run as written."""

import doctest
import re

import sinew
from conftest import DATA


def test_the_readme_python_example_runs(tmp_path, monkeypatch):
    readme = (DATA.parent / "README.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", readme, re.S)
    assert len(blocks) == 2
    monkeypatch.chdir(tmp_path)
    names = {}
    for block in blocks:  # in order, in one namespace, as a reader runs them
        exec(compile(block, "README.md", "exec"), names)
    assert names["g1"]["dof_pos"].shape == ((len(names["walk"]) - 1) // 2 + 1, 29)
    back = sinew.load_clip(str(tmp_path / "walk_locked.bvh"))
    assert len(back) == len(sinew.load_clip("humanoid"))


def test_the_package_docstring_example_runs():
    result = doctest.testmod(sinew)
    assert result.attempted > 0 and result.failed == 0


def test_help_explains_ik():
    assert "goals" in sinew.Model.ik.__doc__ and "ik_batch" in sinew.Model.ik_batch.__doc__
