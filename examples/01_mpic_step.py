"""Build a robot model and an MPIC, push the command toward a wall, compare with plain IC.

    python examples/01_mpic_step.py
"""

import mpic
import numpy as np

robot = mpic.load_robot("ur5")  # example-robot-data UR5, tool frame "tool0"
q = np.array([0.0, -1.2, 1.4, -1.77, -1.57, 0.0])
p0, R0 = robot.forward_kinematics(q)  # tool position [m] and orientation in the base frame

params = mpic.MpicParameters()  # the paper's experiment values: Ts = 2 ms, Np = 10, M/D/K
params.constraints.position_upper = [p0[0] + 0.01, np.inf, np.inf]  # a wall 1 cm ahead in +x
params.constraints.velocity_upper = [0.05, 0.05, 0.05]  # [m/s]
params.constraints.velocity_lower = [-0.05, -0.05, -0.05]
controller = mpic.Mpic(params)
controller.reset(p0)
baseline = mpic.ImpedanceController(params.impedance)
baseline.reset(p0)

push = np.array([20.0, 0.0, 0.0])  # a person pushes 20 N toward the wall [N]
for _ in range(1000):  # 2 s at 2 ms
    out = controller.step(push, p0)  # reference: hold p0 (a (3,) sample or an (Np, 3) preview)
    _, ic = baseline.update(push, p0)

wall = params.constraints.position_upper[0]
print(f"MPIC: p_c,x - wall = {out.command.p[0] - wall:+.2e} m  ({out.status.name}, "
      f"{out.info.iterations} iterations, {out.info.solve_time_us:.1f} us)")
print(f"IC:   p_c,x - wall = {ic.p[0] - wall:+.2e} m  (settles at f/K = 4 cm from the start)")
assert out.command.p[0] <= wall + 1e-9 < ic.p[0]
