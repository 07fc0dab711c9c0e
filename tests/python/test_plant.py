"""The MuJoCo plant: the same arm as the controller's model unless model error is put in on purpose; the
wrist sensor and the controller's sensor path agree on frames and signs; friction, rotor inertia, limits."""

import mpic
import mujoco
import numpy as np
from mpic.robots import example_robot_data_dir, example_robot_urdf, plant_defaults
from mpic.sim.plant import MujocoPlant, PlantSpec, SensorSpec, SurfaceSpec, ToolSpec

Q = np.array([0.3, -1.2, 1.6, -1.9, -1.57, 0.0])


def make_plant(**kw):
    spec = PlantSpec(**{**plant_defaults("ur5", []), **kw})
    return MujocoPlant(example_robot_urdf("ur5"), "tool0", spec, [example_robot_data_dir().parent])


def test_plant_matches_the_controller_model_without_model_error(rng):
    tool = ToolSpec(mass=0.6, com=(0.0, 0.0, 0.05), inertia=(1e-12, 1e-12, 1e-12))  # a point mass, as the model
    plant = make_plant(viscous=(0,) * 6, coulomb=(0,) * 6, armature=(0,) * 6, tool=tool,
                       surface=SurfaceSpec(enabled=False))
    model = mpic.load_robot("ur5")
    model.set_tool_offset([0.0, 0.0, tool.length])
    model.add_tool_payload(tool.mass, tool.com)
    m, d = plant.model, plant.data
    for _ in range(10):
        q, v = rng.uniform(-3, 3, 6), rng.uniform(-1, 1, 6)
        d.qpos[plant.qpos_index], d.qvel[plant.qvel_index] = q, v
        mujoco.mj_forward(m, d)
        M = np.zeros((m.nv, m.nv))
        mujoco.mj_fullM(m, d, M)
        M = M[np.ix_(plant.qvel_index, plant.qvel_index)]
        np.testing.assert_allclose(model.mass_matrix(q), M, atol=1e-9)
        np.testing.assert_allclose(model.nonlinear_effects(q, v), d.qfrc_bias[plant.qvel_index], atol=1e-9)
        p, R = model.forward_kinematics(q)
        tcp, R_tcp = plant.tcp()
        np.testing.assert_allclose(tcp, p, atol=1e-12)
        np.testing.assert_allclose(R_tcp, R, atol=1e-12)


def test_friction_rotor_inertia_and_limits_are_the_plants_own():
    plant = make_plant()
    spec = plant.spec
    np.testing.assert_allclose(plant.model.dof_damping[plant.qvel_index], spec.viscous)
    np.testing.assert_allclose(plant.model.dof_frictionloss[plant.qvel_index], spec.coulomb)
    np.testing.assert_allclose(plant.model.dof_armature[plant.qvel_index], spec.armature)
    limit = mpic.load_robot("ur5").effort_limit
    plant.set_effort_limit(limit)
    plant.reset(Q)
    plant.step(np.full(6, 1e4), 1)  # asks far beyond the limit: the actuator clips
    np.testing.assert_allclose(plant.data.actuator_force, limit)


def test_sensor_and_controller_sensor_path_agree_on_frames_and_signs():
    plant = make_plant(sensor=SensorSpec(bias=(0.3, -0.2, 0.5, 0.01, 0.02, -0.01), force_noise=0.0,
                                         torque_noise=0.0), surface=SurfaceSpec(enabled=False))
    plant.reset(Q)
    tool = plant.spec.tool
    model = mpic.load_robot("ur5")
    model.set_tool_offset([0.0, 0.0, tool.length])
    params = mpic.ControllerParameters()
    params.wrench.tool_mass, params.wrench.tool_com = tool.mass, list(tool.com)
    params.wrench.bias = list(plant.sensor_bias)
    params.wrench.cutoff_frequency = 0.0
    c = mpic.Controller(model, params)
    c.reset(0.0, Q)
    for push in ([0.0, 0.0, 0.0], [15.0, -4.0, 6.0], [-8.0, 9.0, -3.0]):
        plant.apply_human(np.array(push))
        plant.hold()  # the arm held still under the push: the sensor sees weight + push only
        out = c.step(0.002, Q, np.zeros(6), plant.read_wrench())
        np.testing.assert_allclose(out.f_ext, push, atol=1e-6)  # base frame, the person's force
        np.testing.assert_allclose(out.m_ext, np.zeros(3), atol=1e-6)  # applied at the TCP: no moment
