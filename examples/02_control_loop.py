"""The full controller in a closed loop: wrench -> MPIC -> joint map -> ADRC -> torque, on a plant.

The plant is a second rigid-body model of the UR5 (Pinocchio forward dynamics at 1 kHz) with a heavier
tool and joint friction the controller does not know. A person pushes the tool 20 N toward a wall 1 cm
ahead; the MPIC holds the command at the wall and the ADRC keeps the arm on it.

    python examples/02_control_loop.py
"""

import mpic
import numpy as np

robot = mpic.load_robot("ur5")
robot.set_tool_offset([0.0, 0.0, 0.15])  # TCP 15 cm beyond the flange, where the F/T sensor sits
q = np.array([0.3, -1.2, 1.6, -1.9, -1.57, 0.0])
p0, R0 = robot.forward_kinematics(q)

params = mpic.ControllerParameters()  # MPIC + ADRC, paper defaults (period = 2 ms, Np = 10, r0, h0, omega0)
params.mpic.constraints.position_upper = [p0[0] + 0.01, np.inf, np.inf]  # wall 1 cm ahead in +x [m]
controller = mpic.Controller(robot, params)

plant = mpic.load_robot("ur5")  # the "real" arm: 1 kg tool the controller does not know, and friction
plant.set_tool_offset([0.0, 0.0, 0.15])
plant.add_tool_payload(1.0, [0.0, 0.0, 0.08])
qd = np.zeros(6)
controller.reset(0.0, q, qd)  # bumpless: the command starts at FK(q); reference: hold p0, R0
ref, out = controller.make_reference(), controller.make_output()
ref.hold_reference(p0, np.zeros(3), np.zeros(3))
ref.R_d = R0

wall, worst_cmd, worst_tcp, times = p0[0] + 0.01, -np.inf, -np.inf, []
for k in range(1, 2001):  # 4 s
    t = k * controller.period
    push = np.array([20.0 * np.clip((t - 0.5) / 0.5, 0.0, 1.0), 0.0, 0.0])  # base frame, at the TCP [N]
    tcp, R = plant.forward_kinematics(q)
    wrench = np.concatenate([R.T @ push, np.zeros(3)])  # what the wrist sensor reads (sensor axes)
    wrench[3:] = np.cross([0.0, 0.0, 0.15], wrench[:3])  # ... and its moment about the flange
    controller.update(t, q, qd, wrench, ref, out)
    worst_cmd, worst_tcp = max(worst_cmd, out.cartesian.p[0] - wall), max(worst_tcp, tcp[0] - wall)
    times.append(out.update_time_us)
    for _ in range(2):  # plant at 1 kHz, torque held
        tau_ext = plant.jacobian(q).T @ np.concatenate([push, np.zeros(3)])
        friction = 1.0 * qd + 0.8 * np.tanh(qd / 0.005)
        qd = qd + 0.001 * plant.forward_dynamics(q, qd, out.tau + tau_ext - friction)
        q = q + 0.001 * qd

print(f"command p_c,x - wall: {worst_cmd:+.2e} m (max), TCP - wall: {worst_tcp:+.2e} m (max)")
print(f"status {out.status.name}, MPIC {out.mpic_status.name}, "
      f"ESO disturbance torque {out.tracker.eso_disturbance_torque.round(2)} N m")
print(f"controller update: median {np.median(times):.1f} us, max {np.max(times):.1f} us")
assert worst_cmd <= 1e-9 and worst_tcp < 1e-3
