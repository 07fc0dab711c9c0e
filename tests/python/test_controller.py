"""The composed Controller, ADRC and joint map through the Python API: the documented loop, YAML,
errors, hostile inputs, and an independent (numpy) check of fhan and the TD against the spec."""

import math

import mpic
import numpy as np
import pytest

Q0 = np.array([0.3, -1.2, 1.6, -1.9, -1.57, 0.0])


def make_robot(payload=0.0):
    r = mpic.load_robot("ur5")
    r.set_tool_offset([0.0, 0.0, 0.15])
    if payload:
        r.add_tool_payload(payload, [0.0, 0.0, 0.08])
    return r


def fhan_reference(x1, x2, r, h):
    """spec §7, written out independently of the C++."""
    d = r * h
    d0 = h * d
    y = x1 + h * x2
    a0 = math.sqrt(d * d + 8 * r * abs(y))
    a = x2 + (a0 - d) / 2 * np.sign(y) if abs(y) > d0 else x2 + y / h
    return -r * np.sign(a) if abs(a) > d else -r * a / d


def test_fhan_matches_the_spec(rng):
    for _ in range(2000):
        x1, x2 = rng.normal(0, [1.0, 2.0])
        r, h = rng.uniform(1, 50), rng.uniform(1e-3, 0.2)
        assert mpic.fhan(x1, x2, r, h) == pytest.approx(fhan_reference(x1, x2, r, h), abs=1e-12)


def test_td_ramp_lag_and_feedforward():
    Tc, v = 0.002, 0.02
    for ff, expected in ((False, 2 * 0.1 * v), (True, 0.0)):
        td = mpic.TrackingDifferentiator(np.full(6, 20.0), 0.1, Tc, ff)
        for k in range(5000):
            td.update(np.full(6, v * k * Tc), np.full(6, v))
        lag = v * 4999 * Tc - td.position[0]
        assert lag == pytest.approx(expected, abs=0.01 * 2 * 0.1 * v)


def test_eso_converges_to_a_constant_disturbance():
    eso = mpic.ExtendedStateObserver(np.full(6, 90.0), 0.002)
    assert max(eso.spectral_radius(i) for i in range(6)) < 1.0
    q, qd, d = np.zeros(6), np.zeros(6), np.linspace(-3, 3, 6)
    for _ in range(2000):
        u = -100 * eso.position - 20 * eso.velocity - eso.disturbance
        eso.update(q, u)
        a = u + d
        q, qd = q + 0.002 * qd + 0.5 * 0.002**2 * a, qd + 0.002 * a
    np.testing.assert_allclose(eso.disturbance, d, atol=1e-6)


def test_joint_map_reproduces_twist_and_stays_on_fk():
    robot = make_robot()
    jm = mpic.JointMap(robot, mpic.JointMapParameters(), 0.002)
    jm.reset(Q0)
    p0, R0 = robot.forward_kinematics(Q0)
    for k in range(1, 2001):
        t = k * 0.002
        p = p0 + [0.05 * math.sin(t), 0.03 * math.sin(2 * t), 0.0]
        v = np.array([0.05 * math.cos(t), 0.06 * math.cos(2 * t), 0.0])
        c = jm.update(p, v, R0, np.zeros(3), np.zeros(3))
        assert np.abs(robot.jacobian(c.q) @ c.qd - c.twist).max() < 1e-9
        assert np.linalg.norm(robot.forward_kinematics(c.q)[0] - p) < 1e-6


def run_loop(law=mpic.CartesianLaw.mpic, tracker=mpic.JointTrackerType.adrc, seconds=3.0, push=20.0):
    robot, plant = make_robot(), make_robot(payload=1.0)
    q, qd = Q0.copy(), np.zeros(6)
    p0, R0 = robot.forward_kinematics(q)
    params = mpic.ControllerParameters()
    params.cartesian_law, params.joint_tracker = law, tracker
    params.mpic.constraints.position_upper = [p0[0] + 0.01, math.inf, math.inf]
    c = mpic.Controller(robot, params)
    c.reset(0.0, q, qd)
    ref, out = c.make_reference(), c.make_output()
    ref.hold_reference(p0, np.zeros(3), np.zeros(3))
    ref.R_d = R0
    log = []
    for k in range(1, int(seconds / 0.002) + 1):
        t = k * 0.002
        f = np.array([push * np.clip((t - 0.5) / 0.5, 0, 1), 0, 0])
        tcp, R = plant.forward_kinematics(q)
        w = np.concatenate([R.T @ f, np.cross([0, 0, 0.15], R.T @ f)])
        c.update(t, q, qd, w, ref, out)
        log.append((out.cartesian.p[0] - p0[0] - 0.01, tcp[0] - p0[0] - 0.01, out.status))
        for _ in range(2):
            tau_ext = plant.jacobian(q).T @ np.concatenate([f, np.zeros(3)])
            qdd = plant.forward_dynamics(q, qd, out.tau + tau_ext - qd - 0.8 * np.tanh(qd / 0.005))
            qd = qd + 0.001 * qdd
            q = q + 0.001 * qd
    return np.array([r[:2] for r in log]), [r[2] for r in log], out


@pytest.mark.parametrize("law,holds", [(mpic.CartesianLaw.mpic, True), (mpic.CartesianLaw.impedance, False),
                                       (mpic.CartesianLaw.clamped_impedance, True)])
def test_documented_control_loop_holds_the_wall(law, holds):
    excess, statuses, out = run_loop(law)
    if holds:
        assert excess[:, 0].max() <= 1e-9
        assert excess[:, 1].max() < 1e-3
    else:
        assert excess[:, 0].max() > 0.02
    assert all(s in (mpic.ControllerStatus.ok, mpic.ControllerStatus.torque_saturated) for s in statuses)


def test_controller_exposes_its_mpic_qp():
    # Controller.mpic: the Cartesian stage's own MPIC, read-only, for capturing the QPs a closed loop poses
    # (benchmarks/bench_qp.py); None under the plain impedance laws.
    robot = make_robot()
    q = Q0.copy()
    p0, R0 = robot.forward_kinematics(q)
    params = mpic.ControllerParameters()
    params.mpic.constraints.position_upper = [p0[0] + 0.001, math.inf, math.inf]
    c = mpic.Controller(robot, params)
    c.reset(0.0, q, np.zeros(6))
    m = c.mpic
    assert m is not None and m.horizon == params.mpic.Np
    ref, out = c.make_reference(), c.make_output()
    ref.hold_reference(p0 + [0.01, 0.0, 0.0], np.zeros(3), np.zeros(3))  # pulled past the bound: the QP binds
    ref.R_d = R0
    a_prev = np.zeros(3)
    for k in range(1, 200):  # the arm held still (q fixed): the command runs into the bound within a few cycles
        c.update(0.002 * k, q, np.zeros(6), np.zeros(6), ref, out)
        if out.mpic_status == mpic.Status.solved:
            break
        a_prev = np.array(out.cartesian.a)
    assert out.mpic_status == mpic.Status.solved
    n = 3 * params.mpic.Np
    H, A, g = np.asarray(m.hessian), np.asarray(m.constraint_matrix), np.asarray(m.gradient)
    lo, hi = np.asarray(m.constraint_lower), np.asarray(m.constraint_upper)
    assert H.shape == (n, n) and A.shape[1] == n and g.shape == (n,)
    # It is the QP this cycle solved: an independent solve of it gives the acceleration commanded.
    x = np.linalg.solve(H, -g)  # unconstrained optimum (IC) breaks the bound, so rows bind: solve with them
    assert np.any(A @ x > hi + 1e-9) or np.any(A @ x < lo - 1e-9)
    import osqp
    import scipy.sparse as sp
    solver = osqp.OSQP()
    solver.setup(P=sp.csc_matrix(np.triu(H)), q=g, A=sp.csc_matrix(A), l=np.maximum(lo, -1e20), u=np.minimum(hi, 1e20),
                 eps_abs=1e-12, eps_rel=1e-12, max_iter=200000, polishing=True, verbose=False)
    x = solver.solve().x
    np.testing.assert_allclose(a_prev + x[:3], out.cartesian.a, rtol=1e-6, atol=1e-6)
    params.cartesian_law = mpic.CartesianLaw.impedance
    assert mpic.Controller(robot, params).mpic is None


def test_hostile_inputs_through_python(rng):
    robot = make_robot()
    c = mpic.Controller(robot, mpic.ControllerParameters())
    c.reset(0.0, Q0)
    limit = c.torque_limit
    bad = [math.nan, math.inf, -math.inf, 1e300]
    for k in range(1, 600):
        # noisy but plausible readings (the sensor model rejects jumps); the corrupt ones come below
        q, qd, w = Q0 + rng.normal(0, 0.002, 6), rng.normal(0, 1, 6), rng.normal(0, 15, 6)
        which = k % 4
        if k % 2:
            [q, qd, w][which % 3][k % 6] = bad[which]
        out = c.step(k * 0.002, q, qd, w, p_d=rng.normal(0.3, 0.2, 3))
        assert np.all(np.isfinite(out.tau)) and np.all(np.abs(out.tau) <= limit)
        if k % 2:
            assert out.status == mpic.ControllerStatus.invalid_input and out.rejected_inputs != 0


def test_controller_yaml(tmp_path):
    (tmp_path / "c.yaml").write_text(
        """
period: 0.004
mpic: {Np: 8, constraints: {position_upper: [0.4, .inf, .inf]}}
cartesian_law: clamped_impedance
joint_tracker: computed_torque
adrc: {r0: 30, h0: 0.05, omega0: 100, omega_c: [20, 20, 20, 25, 25, 25]}
joint_map: {damping_max: 0.02, orientation: {K: [10, 10, 10], compliant: false}}
wrench: {tool_mass: 0.6, tool_com: [0, 0, 0.08], cutoff_frequency: 30}
torque_limit: [100, 100, 100, 20, 20, 20]
"""
    )
    p = mpic.load_controller_parameters(tmp_path / "c.yaml")
    assert p.mpic.Np == 8 and p.cartesian_law == mpic.CartesianLaw.clamped_impedance
    np.testing.assert_array_equal(p.adrc.r0, [30.0])  # one value: every joint
    assert p.joint_map.orientation.compliant is False and p.wrench.tool_mass == 0.6
    again = mpic.controller_parameters_from_dict(mpic.controller_parameters_to_dict(p))
    assert mpic.controller_parameters_to_dict(again) == mpic.controller_parameters_to_dict(p)
    assert again == p and p.period == 0.004
    mpic.Controller(make_robot(), p)


INVALID = [
    ({"adrc": {"h0": 0}}, r"adrc\.h0 = 0: must be finite and in \(0, 10\] \[s\]"),
    ({"adrc": {"r0": [1, 1, 1, -1, 1, 1]}}, r"adrc\.r0\[3\] = -1"),
    ({"adrc": {"omega0": 1200}}, r"adrc\.omega0\[0\] = 1200: must be < 2 / period = 1000"),
    ({"adrc": {"omega_o": 90}}, r"adrc\.omega_o: unknown field; moved to adrc\.omega0"),
    ({"computed_torque": {"omega_c": 0}}, r"computed_torque\.omega_c\[0\] = 0"),
    ({"joint_map": {"damping_max": -0.1}}, r"joint_map\.damping_max = -0\.1"),
    ({"joint_map": {"correction_iterations": 99}}, r"joint_map\.correction_iterations = 99"),
    ({"joint_map": {"orientation": {"K": [1, 0, 1]}}}, r"joint_map\.orientation\.K\[1\] = 0"),
    ({"wrench": {"tool_mass": -1}}, r"wrench\.tool_mass = -1"),
    ({"wrench": {"cutoff_frequency": -1}}, r"wrench\.cutoff_frequency = -1"),
    ({"wrench": {"force_limit": 0}}, r"wrench\.force_limit = 0"),
    ({"torque_limit": [1, 2, 3, 4, 5, -6]}, r"torque_limit\[5\] = -6"),
    ({"torque_limit_scale": 1.5}, r"torque_limit_scale = 1\.5: must be finite and in \(0, 1\]"),
    ({"cartesian_law": "admittance"}, r"cartesian_law = 'admittance': must be one of mpic, impedance"),
    ({"joint_tracker": "pid"}, r"joint_tracker = 'pid': must be one of adrc, computed_torque"),
    ({"mpic": {"impedance": {"Ts": 0.002}}}, r"mpic\.impedance\.Ts: unknown field; moved to period"),
    ({"period": 0}, r"period = 0: must be finite and in \(0, 1\] \[s\]"),
    ({"mpic": {"Np": 0}}, r"mpic\.Np = 0: must be in \[1, 200\]"),
    ({"mpic": {"Np": 1.5}}, r"mpic\.Np = 1\.5: must be an integer"),
    ({"adrc": {"gain": 1}}, r"adrc\.gain: unknown field; allowed: r0, h0, td_velocity_feedforward, omega0"),
]


@pytest.mark.parametrize("data,message", INVALID, ids=[m.split(" ")[0].replace("\\", "") for _, m in INVALID])
def test_invalid_controller_parameter_is_a_clear_error(data, message):
    with pytest.raises(mpic.MpicError, match=message):
        mpic.controller_parameters_from_dict(data)


def test_per_joint_parameters_take_one_value_or_one_per_joint():
    robot = make_robot()
    p = mpic.controller_parameters_from_dict({"adrc": {"omega_c": [30, 30, 30]}})  # the arm is not known yet
    with pytest.raises(mpic.MpicError, match=r"adrc\.omega_c = 3 values: must have 1 \(every joint\) or 6"):
        mpic.Controller(robot, p)
    p = mpic.controller_parameters_from_dict({"adrc": {"omega_c": 25}, "torque_limit": [50]})
    c = mpic.Controller(robot, p)
    np.testing.assert_array_equal(c.torque_limit, np.full(6, 50.0))


def test_not_reset_and_reset_errors():
    c = mpic.Controller(make_robot(), mpic.ControllerParameters())
    out = c.make_output()
    c.update(0.0, Q0, np.zeros(6), np.zeros(6), c.make_reference(), out)
    assert out.status == mpic.ControllerStatus.not_reset and not out.tau.any()
    with pytest.raises(mpic.MpicError, match=r"q\[2\] = nan: must be finite"):
        c.reset(0.0, [0, 0, math.nan, 0, 0, 0])
