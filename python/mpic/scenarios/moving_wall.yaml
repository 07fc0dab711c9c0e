name: moving_wall
description: >-
  The HRI rectangle with a virtual wall that moves (a safety zone that follows a tracked person): p_c,x <= 0.01 m at
  first, a person pushing the tool into it (20 N along +x from 2 s), the wall closing in to -0.03 m at 0.1 m/s from
  5 s, holding, and opening again at 0.05 m/s from 8 s. The controller is told the wall's motion over its horizon.
figures: {"wall": wall}
robot: {urdf: ur5}  # tool frame, IK seed and plant friction: the arm's (mpic.robots)
task:
  path: {type: rectangle, corner: [-0.05, -0.04], length: 0.15, width: 0.08, v_max: 0.01, a_max: 0.05, j_max: 0.5}
  press_depth: 0.002
  duration: 12.0
controller:
  period: 0.002
  mpic: {impedance: {M: [5, 5, 5], D: [100, 100, 31.6], K: [500, 500, 50]}, Np: 10}
  adrc: {r0: 20, h0: 0.1, omega0: 90}
bounds: {position_upper: [0.01, .inf, .inf]}
walls:
  - {bound: position_upper, axis: 0, points: [[5.0, 0.01], [5.4, -0.03], [8.0, -0.03], [8.8, 0.01]]}
human:
  - {type: ramp, start: 2.0, duration: 9.0, rise: 0.6, force: [20.0, 0.0, 0.0]}
laws: [mpic, clamped_impedance]
quick: {task.duration: 10.0}
