name: rectangle_free
description: Rectangle on a rigid plane, no constraint (paper Sec. 5.1, Fig. 7-10); experiment parameters, Ts = 2 ms.
figures: {"07": path, "08": velocity, "09": joints, "10": eso}
robot: {urdf: ur5}  # tool frame, IK seed and plant friction: the arm's (mpic.robots)
task:
  path: {type: rectangle, corner: [-0.05, -0.04], length: 0.15, width: 0.08, v_max: 0.01, a_max: 0.05, j_max: 0.5}
  press_depth: 0.002
controller:
  period: 0.002
  mpic: {impedance: {M: [5, 5, 5], D: [100, 100, 31.6], K: [500, 500, 50]}, Np: 10}
  adrc: {r0: 20, h0: 0.1, omega0: 90}
laws: [mpic, impedance]
quick: {task.duration: 8.0}
