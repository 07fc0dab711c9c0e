name: rectangle_free
description: >
  Rectangle 0.15 m x 0.08 m on a rigid plane, S-curve at v_max = 0.01 m/s, no constraint
  (paper Sec. 5.1, Fig. 7-10). Experiment parameters, Ts = Tc = 2 ms.
figures: [7, 8, 9, 10]
robot: {urdf: ur5, tool_frame: tool0}
task:
  origin: [0.45, 0.0, 0.05]
  path: {type: rectangle, corner: [-0.05, -0.04], length: 0.15, width: 0.08, v_max: 0.01, a_max: 0.05, j_max: 0.5}
  press_depth: 0.002
controller:
  mpic: {impedance: {Ts: 0.002, M: [5, 5, 5], D: [100, 100, 31.6], K: [500, 500, 50]}, Np: 10}
  adrc: {r0: 20, h0: 0.1, omega_o: 90}
laws: [mpic, impedance]
quick: {task.duration: 8.0}
