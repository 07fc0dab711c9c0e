"""Another arm: the Panda (7 joints, its fingers locked) with a null-space posture, the same controller.

A 20 N push toward a wall 1 cm ahead, on a Pinocchio plant of the same arm; the command stays at the wall.

    python examples/03_other_arm.py
"""

import mpic
import numpy as np

robot = mpic.load_robot("panda")  # 7 joints (fingers locked): robot.dof == 7
robot.set_tool_offset([0.0, 0.0, 0.1])
params = mpic.ControllerParameters()
params.joint_map.posture.rest = [0.0, 0.3, 0.0, -2.2, 0.0, 2.5, 0.785]  # empty: the pose at reset
q = np.array([0.0, 0.3, 0.0, -2.2, 0.0, 2.5, 0.785])
p0, R0 = robot.forward_kinematics(q)
params.mpic.constraints.position_upper = [p0[0] + 0.01, np.inf, np.inf]  # wall 1 cm ahead in +x [m]
controller = mpic.Controller(robot, params)  # q, q̇, τ are 7 long; log columns: ControllerOutput.log_layout(7)

plant = mpic.load_robot("panda")
plant.set_tool_offset([0.0, 0.0, 0.1])
qd = np.zeros(7)
controller.reset(0.0, q, qd)
ref, out = controller.make_reference(), controller.make_output()
ref.hold_reference(p0, np.zeros(3), np.zeros(3))
ref.R_d = R0
worst = -np.inf
for k in range(1, 1501):  # 3 s; from 0.5 s a person pushes 20 N toward the wall
    t = k * controller.period
    push = np.array([20.0 if t > 0.5 else 0.0, 0.0, 0.0])
    R = plant.forward_kinematics(q)[1]
    wrench = np.concatenate([R.T @ push, np.cross([0.0, 0.0, 0.1], R.T @ push)])  # as the wrist sensor reads it
    controller.update(t, q, qd, wrench, ref, out)
    worst = max(worst, out.cartesian.p[0] - (p0[0] + 0.01))
    for _ in range(2):  # the plant at 1 kHz
        tau_ext = plant.jacobian(q).T @ np.concatenate([push, np.zeros(3)])
        qd = qd + 0.001 * plant.forward_dynamics(q, qd, out.tau + tau_ext)
        q = q + 0.001 * qd
assert worst <= 1e-9, worst  # the command never crosses the wall
print(f"7 joints: command past the wall {worst:+.1e} m (max), status {out.status.name}, "
      f"posture error {out.joint.info.posture_error:.3f} rad")
