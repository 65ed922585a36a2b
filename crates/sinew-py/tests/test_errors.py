"""Every error class: ValueError for shapes, NaN and ranges; KeyError with the nearest names;
FileNotFoundError; ValueError with the file and line for malformed files; FileExistsError for a
save that would overwrite. No input crashes the interpreter."""

import numpy as np
import pytest
import sinew


@pytest.fixture(scope="module")
def panda():
    return sinew.load("panda")


@pytest.fixture(scope="module")
def human():
    return sinew.load("humanoid")


def test_bad_shapes_are_value_errors(panda, human):
    with pytest.raises(ValueError, match=r"q: expected shape \(8,\), got \(7,\)"):
        panda.fk(np.zeros(7))
    with pytest.raises(ValueError, match="expected shape"):
        panda.fk(np.zeros((2, 8)))
    with pytest.raises(ValueError, match="3-vector .* or a 4x4"):
        panda.ik({"panda_hand_tcp": [1.0, 2.0]})
    with pytest.raises(ValueError, match=r"targets: expected shape \(N, 3\)"):
        panda.ik_batch("panda_hand_tcp", np.zeros((4, 2)))
    with pytest.raises(ValueError, match=r"q0: expected shape"):
        panda.ik_batch("panda_hand_tcp", np.zeros((4, 3)), q0=np.zeros((3, 8)))
    with pytest.raises(ValueError, match="array of numbers"):
        panda.fk("not numbers")
    with pytest.raises(ValueError, match="complex"):
        panda.fk(np.zeros(8) + 1j)
    with pytest.raises(ValueError, match="expected a dict"):
        panda.ik([("panda_hand_tcp", [0.4, 0.2, 0.5])])
    with pytest.raises(ValueError, match="not a rotation"):
        panda.ik({"panda_hand_tcp": np.diag([2.0, 1.0, 1.0, 1.0])})
    with pytest.raises(ValueError, match="last row"):
        panda.ik({"panda_hand_tcp": np.ones((4, 4))})
    with pytest.raises(ValueError, match="quaternion has length"):
        human.fk(np.zeros(human.nq))
    with pytest.raises(ValueError, match="Posture q_ref"):
        human.ik({"lWrist_end": [0.3, 0.5, 0.3]}, tasks=[sinew.Posture(np.zeros(3))])
    with pytest.raises(ValueError, match="VelocityLimit"):
        panda.ik({"panda_hand_tcp": [0.4, 0.2, 0.5]}, tasks=[sinew.VelocityLimit(1.0, 0.1)])
    with pytest.raises(ValueError, match="no goals"):
        panda.ik({})


def test_nan_and_infinity_are_value_errors(panda):
    q = panda.neutral()
    q[2] = np.nan
    with pytest.raises(ValueError, match="finite"):
        panda.fk(q)
    with pytest.raises(ValueError, match="finite"):
        panda.ik({"panda_hand_tcp": [0.4, np.inf, 0.5]})
    with pytest.raises(ValueError, match="finite"):
        panda.ik({"panda_hand_tcp": [0.4, 0.2, 0.5]}, q0=q)
    t = np.zeros((3, 3))
    t[1, 1] = np.nan
    with pytest.raises(ValueError, match="finite"):
        panda.ik_batch("panda_hand_tcp", t)
    # Numbers too large for forward kinematics to compose: refused, not a NaN in the output.
    with pytest.raises(ValueError, match=r"targets\[0\]: goal 0 .*NaN or infinite"):
        panda.ik_batch("panda_hand_tcp", [[1e308, 0.0, 0.0]])


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"tol": -1.0}, "tol"),
        ({"tol": 0.0}, "tol"),
        ({"tol": float("nan")}, "tol"),
        ({"max_iters": 0}, "max_iters"),
        ({"max_iters": -5}, "max_iters"),
        ({"max_iters": 10**30}, "max_iters"),
        ({"method": "newton"}, "unknown method 'newton'"),
        ({"time_budget": 0.0}, "time_budget"),
        ({"time_budget": float("inf")}, "time_budget"),
        ({"hold": "everything"}, "hold"),
    ],
)
def test_option_values_out_of_range_are_value_errors(panda, kwargs, message):
    with pytest.raises(ValueError, match=message):
        panda.ik({"panda_hand_tcp": [0.4, 0.2, 0.5]}, **kwargs)


@pytest.mark.parametrize("threads", [0, -1, 100000, 10**40, 2.5, True])
def test_threads_out_of_range_are_value_errors(panda, threads):
    with pytest.raises(ValueError, match="threads"):
        panda.ik_batch("panda_hand_tcp", np.zeros((2, 3)), threads=threads)


def test_other_ranges(panda, human):
    with pytest.raises(ValueError, match="seed"):
        panda.random(-1)
    with pytest.raises(ValueError, match="seed"):
        panda.random(2**64)
    with pytest.raises(ValueError, match="weight"):
        sinew.Posture(panda.neutral(), -1.0)
    with pytest.raises(ValueError, match="priority"):
        sinew.Posture(panda.neutral(), 0.1, 300)
    with pytest.raises(ValueError, match="dt"):
        sinew.VelocityLimit(1.0, 0.0)
    with pytest.raises(ValueError, match="speeds must be > 0"):
        sinew.VelocityLimit(-1.0, 0.1)
    with pytest.raises(ValueError, match="scale"):
        sinew.load("panda", scale=-2.0)
    with pytest.raises(ValueError, match="prior"):
        human.ik({"lWrist_end": [0.3, 0.5, 0.3]}, prior=sinew.Prior.load("humanoid"), method="ccd")
    with pytest.raises(ValueError, match="does not fit"):
        panda.ik({"panda_hand_tcp": [0.4, 0.2, 0.5]}, prior=sinew.Prior.load("humanoid"))


def test_unknown_names_are_key_errors_with_the_nearest_names(panda, human):
    with pytest.raises(KeyError, match="panda_hand_tcp"):
        panda.ik({"panda_hand_tpc": [0.4, 0.2, 0.5]})
    with pytest.raises(KeyError, match="did you mean: lWrist"):
        human.fk(human.neutral(), "lWirst")
    with pytest.raises(KeyError, match="panda_joint1"):
        panda.q_index("panda_jiont1")
    with pytest.raises(KeyError, match="panda_link0"):
        panda.jacobian(panda.neutral(), "panda_hand_tcp", base="panda_lnk0")
    with pytest.raises(KeyError, match="panda_hand_tcp"):
        panda.ik_batch("panda_hand", np.zeros((1, 3)), base="panda_hand_tc")
    with pytest.raises(KeyError, match="rWrist_end"):
        human.ik({"lWrist_end": [0.3, 0.5, 0.3]}, tasks=[sinew.Attach("rWrist_edn", "lWrist_end")])
    with pytest.raises(KeyError, match="lWrist"):
        sinew.load_clip("humanoid").edit(pins={"lWirst": [0.2, 1.0, 0.3]})


def test_missing_files_are_file_not_found_errors(tmp_path):
    for f in (sinew.load, sinew.load_clip, sinew.Prior.load):
        with pytest.raises(FileNotFoundError):
            f(str(tmp_path / "missing.bvh"))
    with pytest.raises(FileNotFoundError):
        sinew.load(tmp_path / "robot.urdf")


def test_malformed_files_are_value_errors_with_the_file_and_line(tmp_path):
    bvh = tmp_path / "bad.bvh"
    bvh.write_text(
        "HIERARCHY\nROOT hips\n{\n  OFFSET 0 0 0\n  CHANNELS 6 Xposition Yposition Zposition"
        " Zrotation Xrotation Yrotation\n  JOINT knee\n  {\n    OFFSET 0 -1 zero\n"
    )
    for f in (sinew.load, sinew.load_clip):
        with pytest.raises(ValueError) as e:
            f(str(bvh))
        assert str(bvh) in str(e.value) and "line 8" in str(e.value), str(e.value)
    urdf = tmp_path / "bad.urdf"
    urdf.write_text('<robot name="r">\n  <link name="a"/>\n  <joint name="j" type="revolute">\n')
    with pytest.raises(ValueError) as e:
        sinew.load(str(urdf))
    assert str(urdf) in str(e.value)
    prior = tmp_path / "bad.json"
    prior.write_text("{ not json")
    with pytest.raises(ValueError) as e:
        sinew.Prior.load(str(prior))
    assert str(prior) in str(e.value)
    other = tmp_path / "model.obj"
    other.write_text("v 0 0 0\n")
    with pytest.raises(ValueError, match=r"\.bvh, \.urdf, .*\.sdf"):
        sinew.load(str(other))
    with pytest.raises(ValueError):
        sinew.load(str(tmp_path))


def test_saving_over_an_existing_file_needs_overwrite(tmp_path):
    clip = sinew.load_clip("humanoid")
    out = tmp_path / "walk.bvh"
    out.write_text("keep me")
    with pytest.raises(FileExistsError):
        clip.save(str(out))
    assert out.read_text() == "keep me"
    clip.save(str(out), overwrite=True)
    assert out.read_text().startswith("HIERARCHY")
    prior = sinew.Prior.load("humanoid")
    with pytest.raises(FileExistsError):
        prior.save(str(out))
    with pytest.raises(ValueError, match="does not exist"):
        clip.save(str(tmp_path / "no_such_folder" / "x.bvh"))
