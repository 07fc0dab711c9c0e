name: variable_impedance
description: >-
  Variable impedance: stiff while it tracks the rectangle (K = 500 N/m), soft while a person guides the tool (K = 50
  N/m, D = 60 N s/m from 4 s, ramped over 0.3 s; a 10 N pull along +y for 4 s), stiff again from 12 s, once the
  arm has come back (ramped over 0.5 s). The gains change without a jump in the command (Controller.set_impedance).
figures: {"impedance": impedance}
robot: {urdf: ur5}  # tool frame, IK seed and plant friction: the arm's (mpic.robots)
task:
  path: {type: rectangle, corner: [-0.05, -0.04], length: 0.15, width: 0.08, v_max: 0.01, a_max: 0.05, j_max: 0.5}
  press_depth: 0.002
  duration: 15.0
controller:
  period: 0.002
  mpic: {impedance: {M: [5, 5, 5], D: [100, 100, 31.6], K: [500, 500, 50]}, Np: 10}
  adrc: {r0: 20, h0: 0.1, omega0: 90}
bounds: {position_upper: [0.01, .inf, .inf]}
impedance_changes:
  - {time: 4.0, K: [50, 50, 50], D: [60, 60, 31.6], ramp: 0.3}
  - {time: 12.0, K: [500, 500, 50], D: [100, 100, 31.6], ramp: 0.5}
human:
  - {type: ramp, start: 4.5, duration: 4.0, rise: 0.5, force: [0.0, 10.0, 0.0]}
laws: [mpic, impedance]
quick: {task.duration: 13.0}
