name: fr3_rectangle_hri
description: >-
  The paper's rectangle with p_c,x <= 0.01 m and a person pushing at the bound (Sec. 5.4) on a Franka FR3 through
  libfranka at 1 kHz, the force from the momentum observer: away from the bound (f_x < 0) from 7.5 s, into it (f_x > 0)
  from 12 s, along it (f_y) at 18 s.
robot: {urdf: fr3}
task:
  path: {type: rectangle, corner: [-0.05, -0.04], length: 0.15, width: 0.08, v_max: 0.01, a_max: 0.05, j_max: 0.5}
  press_depth: 0.002
plant:
  tool: {length: 0.1034, mass: 0.73, com: [-0.01, 0.0, 0.03]}  # the Franka Hand (libfranka's default TCP and load)
# The controller's model carries the hand as the robot's own model does; there is no sensor to tare.
model_error: {tool_mass_factor: 1.0, tool_com_offset: [0.0, 0.0, 0.0], tare: false}
controller:
  period: 0.001
  robot_adds_gravity: true
  torque_rate_limit: 1000.0  # libfranka: 1000 N m/s, 1 N m per 1 ms
  wrench: {source: observer, cutoff_frequency: 0.0}
  mpic: {impedance: {M: [5, 5, 5], D: [100, 100, 31.6], K: [500, 500, 50]}, Np: 10}
  adrc: {r0: 20, h0: 0.1, omega0: 90}
bounds: {position_upper: [0.01, .inf, .inf]}
human:
  - {type: ramp, start: 7.5, duration: 3.0, rise: 0.6, force: [-20.0, 0.0, 0.0]}
  - {type: ramp, start: 12.0, duration: 3.0, rise: 0.6, force: [20.0, 0.0, 0.0]}
  - {type: bump, start: 18.0, duration: 2.0, force: [0.0, 10.0, 0.0]}
laws: [mpic]
quick: {task.duration: 16.0}
