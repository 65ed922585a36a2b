"""Clips: load_clip / save round trips, edits checked by the positions of the written clip, and
pose priors fitted, saved and loaded."""

import numpy as np
import pytest
import sinew
from conftest import DATA


@pytest.mark.parametrize("name", ["games105_walk60.bvh", "cmu_131_03.bvh"])
def test_an_unchanged_clip_round_trips_exactly(tmp_path, name):
    src = DATA / "bvh" / name
    clip = sinew.load_clip(str(src))
    out = tmp_path / name
    clip.save(out)
    back = sinew.load_clip(str(out))
    # The file's own values are written back where a frame is unchanged: the same text values,
    # so the same configurations.
    np.testing.assert_array_equal(back.q, clip.q)
    assert back.fps == clip.fps and len(back) == len(clip)
    assert back.model.frame_names == clip.model.frame_names


def test_changed_frames_round_trip_through_euler_angles(tmp_path):
    clip = sinew.load_clip("humanoid")
    human = clip.model
    q = clip.q.copy()
    # Turn the left elbow on every frame by a new rotation.
    i = human.q_index("lElbow")
    half = 0.3
    q[:, i : i + 4] = [np.sin(half), 0.0, 0.0, np.cos(half)]
    changed = clip.with_q(q)
    out = tmp_path / "changed.bvh"
    changed.save(out)
    back = sinew.load_clip(str(out))
    # BVH stores degrees with six decimals: positions agree to that rounding.
    np.testing.assert_allclose(back.positions(), changed.positions(), atol=1e-5)
    assert not np.allclose(back.positions(), clip.positions(), atol=1e-3)


def test_with_q_checks_its_frames():
    clip = sinew.load_clip("humanoid")
    with pytest.raises(ValueError, match="expected shape"):
        clip.with_q(np.zeros((3, 5)))
    with pytest.raises(ValueError, match="quaternion"):
        clip.with_q(np.zeros((3, clip.model.nq)))
    assert len(clip.with_q(clip.q[:10])) == 10


def test_edit_pins_a_hand_with_the_feet_locked(tmp_path):
    # The idle clip: the character stands, so a world point near the hand stays in reach.
    clip = sinew.load_clip(str(DATA / "bvh" / "games105_idle.bvh"))
    names = clip.model.frame_names
    target = clip.positions()[0, names.index("lWrist")] + [0.0, 0.1, 0.0]
    edited = clip.edit(lock_feet=True, pins={"lWrist": target})
    assert len(edited) == len(clip)
    out = tmp_path / "edited.bvh"
    edited.save(out)
    back = sinew.load_clip(str(out))
    pos = back.positions()
    # The pin is met on every frame to the rig's tolerance (1e-5 leg lengths, under 1e-5 m
    # here), after the file's rounding to six decimals (about 1e-7 m along the arm).
    err = np.linalg.norm(pos[:, names.index("lWrist")] - target, axis=1)
    assert err.max() < 1e-5
    # The original clip is unchanged by the edit.
    np.testing.assert_array_equal(clip.q, sinew.load_clip(str(DATA / "bvh" / "games105_idle.bvh")).q)


def test_prior_fit_save_load(tmp_path):
    idle = sinew.load_clip(str(DATA / "bvh" / "games105_idle.bvh"))
    prior = sinew.Prior.fit([idle], components=2, mirror=True)
    assert prior.name == "gmm-2"
    path = tmp_path / "prior.json"
    prior.save(path)
    again = sinew.Prior.load(str(path))
    for f in (0, 50, 100):
        q = idle.q[f]
        assert again.nll(idle.model, q) == pytest.approx(prior.nll(idle.model, q), rel=1e-12)
    # A pose of the clip is likelier under the prior than a random pose.
    assert prior.nll(idle.model, idle.q[10]) < prior.nll(idle.model, idle.model.random(3))
    with pytest.raises(ValueError, match="components"):
        sinew.Prior.fit([idle], components=0)
    with pytest.raises(ValueError, match="sinew.Clip"):
        sinew.Prior.fit([idle.model])
