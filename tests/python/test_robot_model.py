"""The controller's Pinocchio model agrees with MuJoCo's own dynamics on the same URDF."""

import re

import mpic
import mujoco
import numpy as np
import pytest


def mujoco_model_from_urdf(path):
    text = open(path).read()
    # Dynamics need no geometry; MuJoCo reads no .dae meshes, so drop visual and collision elements.
    text = re.sub(r"<visual>.*?</visual>", "", text, flags=re.S)
    text = re.sub(r"<collision>.*?</collision>", "", text, flags=re.S)
    text = re.sub(r"<gazebo.*?</gazebo>", "", text, flags=re.S)
    text = re.sub(r"<transmission.*?</transmission>", "", text, flags=re.S)
    text = re.sub(r"(<robot[^>]*>)", r'\1<mujoco><compiler fusestatic="false" discardvisual="true"/></mujoco>',
                  text, count=1)
    return mujoco.MjModel.from_xml_string(text)


def test_dynamics_match_mujoco(ur5, rng):
    m = mujoco_model_from_urdf(ur5.urdf_path)
    assert m.nv == 6
    d = mujoco.MjData(m)
    wrist = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "wrist_3_link")
    for _ in range(20):
        q, v = rng.uniform(-np.pi, np.pi, 6), rng.uniform(-2, 2, 6)
        d.qpos[:], d.qvel[:] = q, v
        mujoco.mj_forward(m, d)
        M = np.zeros((6, 6))
        mujoco.mj_fullM(m, d, M)
        np.testing.assert_allclose(ur5.mass_matrix(q), M, atol=1e-10)
        np.testing.assert_allclose(ur5.nonlinear_effects(q, v), d.qfrc_bias, atol=1e-9)
        d.qvel[:] = 0
        mujoco.mj_forward(m, d)
        np.testing.assert_allclose(ur5.gravity(q), d.qfrc_bias, atol=1e-9)
        p_tool, _ = ur5.forward_kinematics(q)
        jacp, jacr = np.zeros((3, 6)), np.zeros((3, 6))
        mujoco.mj_jac(m, d, jacp, jacr, p_tool, wrist)
        J = ur5.jacobian(q)
        np.testing.assert_allclose(J[:3], jacp, atol=1e-10)
        np.testing.assert_allclose(J[3:], jacr, atol=1e-10)


def test_forward_dynamics_inverts_inverse(ur5, rng):
    q, v, tau = rng.normal(size=6), rng.normal(size=6), rng.normal(size=6) * 10
    qdd = ur5.forward_dynamics(q, v, tau)
    np.testing.assert_allclose(ur5.mass_matrix(q) @ qdd + ur5.nonlinear_effects(q, v), tau, atol=1e-9)


def test_limits_come_from_the_urdf(ur5):
    assert np.all(np.asarray(ur5.effort_limit) > 0)
    assert ur5.dof == 6


def test_missing_frame_lists_choices():
    with pytest.raises(mpic.MpicError, match=r"tool_frame = 'flange_x'.*tool0"):
        mpic.load_robot(str(mpic.example_robot_urdf("ur5")), "flange_x")


def test_unknown_example_robot():
    with pytest.raises(mpic.MpicError,
                       match=r"robot = 'ur42': must be one of kinova, panda, ur10, ur3, ur5, xarm7, z1"):
        mpic.example_robot_urdf("ur42")
