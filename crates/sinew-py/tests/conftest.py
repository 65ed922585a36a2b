"""Shared helpers of the sinew Python tests: the repository's data folder and NumPy geometry
written independently of the library (rotations from Euler angles, roll-pitch-yaw, axis-angle,
quaternions)."""

import pathlib

import numpy as np
import pytest

DATA = pathlib.Path(__file__).resolve().parents[3] / "data"


@pytest.fixture
def data():
    assert DATA.is_dir(), f"the repository's data folder is missing: {DATA}"
    return DATA


def rot_axis(axis, angle):
    """Rotation matrix about a unit axis (Rodrigues)."""
    a = np.asarray(axis, float)
    a = a / np.linalg.norm(a)
    k = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k


def rpy(r, p, y):
    """URDF roll-pitch-yaw: R = Rz(y) Ry(p) Rx(r)."""
    return rot_axis([0, 0, 1], y) @ rot_axis([0, 1, 0], p) @ rot_axis([1, 0, 0], r)


def quat_xyzw(q):
    """Rotation matrix of a unit quaternion [x, y, z, w]."""
    x, y, z, w = np.asarray(q, float) / np.linalg.norm(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def transform(rot, pos):
    t = np.eye(4)
    t[:3, :3] = rot
    t[:3, 3] = pos
    return t


def rotation_angle(r1, r2):
    """Angle of the rotation between two rotation matrices [rad]."""
    c = (np.trace(r1.T @ r2) - 1) / 2
    return float(np.arccos(np.clip(c, -1.0, 1.0)))
