name: rectangle_velocity
description: Rectangle, velocity constraint v_x <= 0.005 m/s against a 0.01 m/s reference (paper Sec. 5.3, Fig. 19-20).
figures: {"19": path, "20": velocity}
robot: {urdf: ur5}  # tool frame, IK seed and plant friction: the arm's (mpic.robots)
task:
  path: {type: rectangle, corner: [-0.05, -0.04], length: 0.15, width: 0.08, v_max: 0.01, a_max: 0.05, j_max: 0.5}
  press_depth: 0.002
controller:
  period: 0.002
  mpic: {impedance: {M: [5, 5, 5], D: [100, 100, 31.6], K: [500, 500, 50]}, Np: 10}
  adrc: {r0: 20, h0: 0.1, omega0: 90}
bounds: {velocity_upper: [0.005, .inf, .inf]}
laws: [mpic, impedance, clamped_impedance]
quick: {task.duration: 6.0}
