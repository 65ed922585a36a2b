"""sinew.retarget: the NPZ arrays of a retarget, checked by forward kinematics composed in NumPy
from the URDF, against the file's joint limits, and on bad input."""

import xml.etree.ElementTree as ET

import numpy as np
import pytest
import sinew
from conftest import DATA, quat_xyzw, transform
from test_fk import urdf_fk

G1 = DATA / "urdf" / "unitree_g1_29dof.urdf"


class ByName:
    """What urdf_fk asks of a model: the index of a joint's value, here in `joint_names`."""

    def __init__(self, names):
        self.names = list(names)

    def q_index(self, name):
        return self.names.index(name)


def test_a_walk_onto_g1_matches_the_urdf_composed_in_numpy():
    clip = sinew.load_clip("humanoid")
    r = sinew.retarget(clip, "g1")
    n, ndof, nb = len(clip), len(r["joint_names"]), len(r["body_names"])
    assert r["fps"] == pytest.approx(clip.fps)
    assert r["root_pos"].shape == (n, 3) and r["root_rot"].shape == (n, 4)
    assert r["dof_pos"].shape == (n, ndof) and ndof == 29
    assert r["body_pos"].shape == (n, nb, 3) and r["q"].shape[0] == n
    assert np.all(np.isfinite(r["q"]))
    np.testing.assert_allclose(np.linalg.norm(r["root_rot"], axis=1), 1.0, atol=1e-9)
    dofs = ByName(r["joint_names"])
    for f in range(0, n, 15):
        root = transform(quat_xyzw(r["root_rot"][f]), r["root_pos"][f])
        poses = urdf_fk(G1, dofs, r["dof_pos"][f])
        for b, name in enumerate(r["body_names"]):
            np.testing.assert_allclose(r["body_pos"][f, b], (root @ poses[name])[:3, 3], atol=1e-9)
    # Every joint within the file's limits on every frame.
    limits = {
        j.get("name"): (float(j.find("limit").get("lower")), float(j.find("limit").get("upper")))
        for j in ET.parse(G1).getroot().findall("joint")
        if j.get("type") == "revolute"
    }
    for k, name in enumerate(r["joint_names"]):
        lo, hi = limits[name]
        assert np.all(r["dof_pos"][:, k] >= lo - 1e-9) and np.all(r["dof_pos"][:, k] <= hi + 1e-9), name
    # The pelvis follows the walk forward: the root travels (the GAMES-105 walk covers metres).
    assert np.linalg.norm(r["root_pos"][-1, :2] - r["root_pos"][0, :2]) > 0.5


def test_resampling_and_a_character_target():
    clip = sinew.load_clip("humanoid")
    r = sinew.retarget(clip, "g1", fps=30)
    assert r["fps"] == 30 and abs(len(r["q"]) - (len(clip) - 1) / 2 - 1) <= 1
    onto = sinew.retarget(clip, "humanoid")
    assert onto["q"].shape == clip.q.shape
    assert onto["dof_pos"].shape[1] == 0  # a character's joints are balls, not one-DOF joints


def test_bad_input_is_a_python_error_naming_what_is_wrong(tmp_path):
    clip = sinew.load_clip("humanoid")
    with pytest.raises(ValueError, match="fps"):
        sinew.retarget(clip, "g1", fps=0)
    with pytest.raises(ValueError, match="scale"):
        sinew.retarget(clip, "g1", scale=-1)
    with pytest.raises(ValueError, match="pelvis|key bodies"):
        sinew.retarget(clip, "panda")
    with pytest.raises(FileNotFoundError):
        sinew.retarget(clip, tmp_path / "nope.urdf")
    with pytest.raises(ValueError, match="mapping|unknown"):
        sinew.retarget(clip, "g1", map='{"left_wrist": "no_such_link"}')
    fixed = tmp_path / "g1_fixed.urdf"
    fixed.write_text(G1.read_text())
    with pytest.raises(ValueError, match="floating"):
        sinew.retarget(clip, fixed)
    assert sinew.retarget(clip, fixed, floating_base=True)["q"].shape[0] == len(clip)
