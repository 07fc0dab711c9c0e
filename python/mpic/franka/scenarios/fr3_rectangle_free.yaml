name: fr3_rectangle_free
description: >-
  The paper's rectangle (Sec. 5.1) on a Franka FR3 pressing on a table, through libfranka at 1 kHz: the external
  force from the momentum observer (no wrist sensor), the gravity left to the robot, libfranka's torque-rate limit.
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
laws: [mpic]
quick: {task.duration: 8.0}
