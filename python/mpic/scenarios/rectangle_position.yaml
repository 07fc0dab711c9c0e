name: rectangle_position
description: Rectangle, position constraint p_c,x <= 0.01 m in the task frame (paper Sec. 5.2, Fig. 11-14).
figures: {"11": path, "12": velocity, "13": joints, "14": eso, "margin": margin}
robot: {urdf: ur5}  # tool frame, IK seed and plant friction: the arm's (mpic.robots)
task:
  path: {type: rectangle, corner: [-0.05, -0.04], length: 0.15, width: 0.08, v_max: 0.01, a_max: 0.05, j_max: 0.5}
  press_depth: 0.002
controller:
  period: 0.002
  mpic: {impedance: {M: [5, 5, 5], D: [100, 100, 31.6], K: [500, 500, 50]}, Np: 10}
  adrc: {r0: 20, h0: 0.1, omega0: 90}
bounds: {position_upper: [0.01, .inf, .inf]}
laws: [mpic, impedance, clamped_impedance]
quick: {task.duration: 10.0}
