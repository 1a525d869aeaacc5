"""Shared fixtures: the mohawk scene and its KDSM, built once per test session."""
import numpy as np
import pytest

import kdsm
from kdsm import scenes
from kdsm.scenes.skeleton import rotation


@pytest.fixture(scope="session")
def mohawk():
    return scenes.build("mohawk", scale=1.0)


@pytest.fixture(scope="session")
def mohawk_kdsm(mohawk):
    return kdsm.build_kdsm(mohawk.body, mohawk.groom, cell_size=mohawk.kdsm_cell_size)


def rigid(axis, angle, translation) -> np.ndarray:
    """4x4 rigid transform: rotation by `angle` about unit `axis`, then `translation`."""
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    r = np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k
    m = np.eye(4)
    m[:3, :3] = r
    m[:3, 3] = translation
    return m


def posed(body, joint_world):
    """A copy of `body` whose animation is the given (F,J,4,4) joint transforms."""
    import dataclasses

    return dataclasses.replace(body, joint_world=np.asarray(joint_world, np.float64))


def bent_neck(body, angle):
    """One frame with the neck and head pitched forward by `angle` radians in total."""
    from kdsm.scenes import mohawk as m
    from kdsm.scenes.skeleton import forward_kinematics

    rot = np.tile(np.eye(3), (1, len(m.JOINTS), 1, 1))
    rot[0, 1] = rotation("x", 0.5 * angle)
    rot[0, 2] = rotation("x", 0.5 * angle)
    return posed(body, forward_kinematics(m.PARENTS, m.REST, rot))
