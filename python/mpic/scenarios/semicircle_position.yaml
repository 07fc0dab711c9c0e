name: semicircle_position
description: Closed semicircle, position constraint p_c,x <= 0.05 m (paper Sec. 4, Fig. 3b).
figures: {"03b": path, "margin": margin}
robot: {urdf: ur5}  # tool frame, IK seed and plant friction: the arm's (mpic.robots)
task:
  origin: [0.38, -0.46, 0.05]
  path: {type: semicircle, center: [0.0675, 0.46], radius: 0.0825, v_max: 0.02, a_max: 0.05, j_max: 0.5}
plant: {surface: {enabled: false}}
controller:
  period: 0.01
  mpic: {impedance: {M: [5, 5, 5], D: [70.7, 70.7, 31.6], K: [250, 250, 50]}, Np: 10}
  # The paper gives no ADRC values for its simulation; at period = 10 ms its experiment's omega0 = 90 rad/s
  # drives this torque-controlled arm unstable, so the bandwidths are lowered (omega_c = omega0 / 3.3).
  adrc: {r0: 20, h0: 0.1, omega0: 50, omega_c: 15}
bounds: {position_upper: [0.05, .inf, .inf]}
laws: [mpic, impedance, clamped_impedance]
quick: {task.duration: 8.0}
