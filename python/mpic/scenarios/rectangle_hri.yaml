name: rectangle_hri
description: >-
  Rectangle with p_c,x <= 0.01 m and a person pushing at the bound (paper Sec. 5.4, Fig. 15-18):
  away from it (f_x < 0) from 7.5 s, into it (f_x > 0) from 12 s, along it (f_y) at 18 s.
figures: {"15": path, "16": force, "17": joints, "18": eso, "margin": margin}
robot: {urdf: ur5}  # tool frame, IK seed and plant friction: the arm's (mpic.robots)
task:
  path: {type: rectangle, corner: [-0.05, -0.04], length: 0.15, width: 0.08, v_max: 0.01, a_max: 0.05, j_max: 0.5}
  press_depth: 0.002
controller:
  period: 0.002
  mpic: {impedance: {M: [5, 5, 5], D: [100, 100, 31.6], K: [500, 500, 50]}, Np: 10}
  adrc: {r0: 20, h0: 0.1, omega0: 90}
bounds: {position_upper: [0.01, .inf, .inf]}
human:
  - {type: ramp, start: 7.5, duration: 3.0, rise: 0.6, force: [-20.0, 0.0, 0.0]}
  - {type: ramp, start: 12.0, duration: 3.0, rise: 0.6, force: [20.0, 0.0, 0.0]}
  - {type: bump, start: 18.0, duration: 2.0, force: [0.0, 10.0, 0.0]}
laws: [mpic, impedance, clamped_impedance]
quick: {task.duration: 16.0}
