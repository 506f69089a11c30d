"""The heading frame of a humanoid whose root x axis points up the spine (Bandai's BVH): with
env.heading_axis 'auto' its heading comes from an axis that stays horizontal, so sway does
not swing it; the default 'x' follows the lean (core.envs.config)."""
import numpy as np
import pytest

from core.envs.config import EnvConfig, RewardConfig
from core.envs.frames import heading_difference, heading_quat, rotate
from core.envs.imitation import ImitationEnv
from core.humanoid import build
from core.mocap import load
from core.reference import make_reference
from core.rotations import quat_mul
from conftest import mocap


def axis_quat(axis, angle):
    axis = np.asarray(axis, float)
    return np.concatenate([[np.cos(angle / 2)], np.sin(angle / 2) * axis / np.linalg.norm(axis)])


@pytest.fixture(scope="module")
def bandai():
    clip = load(mocap("bandai/dataset-2_normal/dataset-2_walk_normal_001.bvh"))
    hum = build(clip)
    return hum, make_reference(clip, hum)


def test_the_humanoids_heading_axis_is_a_horizontal_one(bandai):
    hum, ref = bandai
    assert list(hum.heading_axis) == [0.0, 1.0, 0.0], "Bandai's root x points up the spine"
    cmu = build(load(mocap("cmu/amc/05_06.amc"), asf=mocap("cmu/asf/08.asf")))
    assert list(cmu.heading_axis) == [1.0, 0.0, 0.0]
    # In the clip, the chosen axis stays near the floor's plane; x stands near the vertical.
    q = ref.qpos[:, 3:7]
    up_of = lambda axis: np.abs(rotate(q, np.broadcast_to(axis, q.shape[:-1] + (3,)))[:, 2])
    assert up_of(hum.heading_axis).max() < 0.5 and up_of(np.eye(3)[0]).min() > 0.8


def test_sway_leaves_the_heading_alone_on_the_chosen_axis():
    # A Bandai-like root: turned 0.7 rad, standing on its side frame (x up), swaying 5 degrees.
    stand = axis_quat([0, 1, 0], -np.pi / 2 + 0.05)  # x up, a little off
    turned = quat_mul(axis_quat([0, 0, 1], 0.7), stand)
    swayed = quat_mul(axis_quat([1, 0, 0], np.deg2rad(5)), turned)
    y = np.array([0.0, 1.0, 0.0])
    drift_y = abs(heading_difference(heading_quat(turned, y), heading_quat(swayed, y)))
    drift_x = abs(heading_difference(heading_quat(turned), heading_quat(swayed)))
    assert drift_y < 0.1 and drift_x > 0.5, (drift_y, drift_x)
    # An axis given as x is the closed form's; the general path agrees with it.
    q = quat_mul(axis_quat([0, 0, 1], 0.3), axis_quat([1, 1, 0], 0.2))
    assert np.allclose(heading_quat(q, np.eye(3)[0]), heading_quat(q))
    via_y = heading_quat(q, y)  # the y axis's yaw is a quarter turn on from x's, up to the tilt
    assert heading_difference(heading_quat(q), via_y) == pytest.approx(np.pi / 2, abs=0.05)


def test_envs_use_the_roots_x_unless_told_auto(bandai):
    hum, ref = bandai
    auto = ImitationEnv(hum, ref, EnvConfig(num_envs=1, num_threads=1, heading_axis="auto"), RewardConfig())
    old = ImitationEnv(hum, ref, EnvConfig(num_envs=1, num_threads=1), RewardConfig())
    assert list(auto.heading_axis) == [0.0, 1.0, 0.0] and old.heading_axis is None
    assert auto.residual.heading_axis is auto.heading_axis, "the implicit wrench is in the same frame"
    # Walking forward, the root velocity seen in the heading frame keeps its direction on
    # the horizontal axis; on x it swings with the lean.
    auto.reset(seed=0)
    lin = auto.ref_arrays["lin_vel"][:, :2]
    speed = np.linalg.norm(lin, axis=1)
    moving = speed > 0.5
    angle = np.arctan2(lin[moving, 1], lin[moving, 0])
    old_lin = old.ref_arrays["lin_vel"][moving, :2]
    old_angle = np.arctan2(old_lin[:, 1], old_lin[:, 0])
    spread = lambda a: np.abs(np.angle(np.exp(1j * (a - np.angle(np.exp(1j * a).mean()))))).mean()
    assert spread(angle) < 0.25 and spread(old_angle) > 2 * spread(angle), (spread(angle), spread(old_angle))
    with pytest.raises(Exception, match="heading_axis"):
        EnvConfig(heading_axis="z")
