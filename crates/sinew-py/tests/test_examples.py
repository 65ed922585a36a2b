"""The examples under crates/sinew-py/examples run, and their outputs are checked independently:
the written BVH poses by forward kinematics, the swept trajectory by the joint speeds of the URDF,
the clips converted in a process pool by how far the feet slide."""

import pathlib
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET

import numpy as np
import sinew
from conftest import DATA

EXAMPLES = pathlib.Path(__file__).resolve().parents[1] / "examples"


def run(name, *args):
    out = subprocess.run(
        [sys.executable, str(EXAMPLES / name), *map(str, args)], capture_output=True, text=True, timeout=600
    )
    assert out.returncode == 0, out.stderr
    return out.stdout


def test_games105_lab(tmp_path):
    run("games105_lab.py", "--out", tmp_path)
    cases = {
        "part1_hand": ("RootJoint", {"lWrist_end": [0.5, 0.75, 0.5]}),
        "part2_one_hand": ("lToeJoint_end", {"lWrist_end": [0.5, 0.5, 0.5]}),
        "part2_two_hands": ("lToeJoint_end", {"lWrist_end": [0.5, 0.5, 0.5], "rWrist_end": [0.0, 0.5, 0.5]}),
    }
    rest = sinew.load("humanoid")
    for name, (base, goals) in cases.items():
        clip = sinew.load_clip(str(tmp_path / f"{name}.bvh"))
        assert len(clip) == 1
        q = clip.q[0]
        # The file holds degrees to six decimals: the goals are met to the solver's 1e-4 m plus
        # that rounding.
        for frame, p in goals.items():
            assert np.linalg.norm(clip.model.fk(q, frame)[:3, 3] - p) < 1e-4 + 1e-5
        # The base stayed where it is in the rest pose.
        held = rest.fk(rest.neutral(), base)[:3, 3]
        assert np.linalg.norm(clip.model.fk(q, base)[:3, 3] - held) < 1e-5


def test_robot_arm_sweep_keeps_the_urdf_joint_speeds(tmp_path):
    out = tmp_path / "q.npy"
    text = run("robot_arm.py", "--out", out)
    assert "pose goal: converged" in text
    path = np.load(out)
    arm = sinew.load(str(DATA / "urdf" / "franka_panda.urdf"))
    assert path.shape == (200, arm.nq)
    speeds = {}
    for j in ET.parse(DATA / "urdf" / "franka_panda.urdf").getroot().findall("joint"):
        lim = j.find("limit")
        if j.get("type") in ("revolute", "prismatic") and lim is not None and j.find("mimic") is None:
            speeds[arm.q_index(j.get("name"))] = float(lim.get("velocity"))
    steps = np.abs(np.diff(path, axis=0))
    for i, v in speeds.items():
        assert steps[:, i].max() <= v * 0.01 + 1e-12
    # The circle is tracked: the tool on the circle at every step.
    goal_z = 0.5
    for q in path:
        p = arm.fk(q, "panda_hand_tcp")[:3, 3]
        assert abs(p[2] - goal_z) < 1e-4
        assert abs(np.hypot(p[0] - 0.35, p[1]) - 0.1) < 1e-4


def contact_slide(before, after, foot):
    """Mean horizontal motion per frame of a foot, in the original clip and in the edited one, on
    the frames where the original has it planted: within 3 cm of its lowest height and moving
    less than 1 cm per frame (the GAMES-105 clips are y-up, in metres)."""
    i = before.model.frame_names.index(foot)
    p, q = before.positions()[:, i], after.positions()[:, i]
    step = lambda x: np.linalg.norm(np.diff(x[:, [0, 2]], axis=0), axis=1)  # noqa: E731
    planted = (p[1:, 1] < p[:, 1].min() + 0.03) & (step(p) < 0.01)
    assert planted.sum() >= 5
    return step(p)[planted].mean(), step(q)[planted].mean()


def test_convert_clips_in_a_process_pool(tmp_path):
    src = tmp_path / "in"
    src.mkdir()
    names = ["games105_walk60.bvh", "games105_run_forward.bvh"]
    for n in names:
        shutil.copy(DATA / "bvh" / n, src / n)
    run("convert_clips.py", src, tmp_path / "out", "--workers", 2)
    for n in names:
        before = sinew.load_clip(str(src / n))
        after = sinew.load_clip(str(tmp_path / "out" / n))
        assert len(after) == len(before) and after.fps == before.fps
        # The rig locks the balls of the feet (the toe joints) during their contacts.
        for foot in ("lToeJoint", "rToeJoint"):
            slide_before, slide_after = contact_slide(before, after, foot)
            assert slide_after < slide_before
