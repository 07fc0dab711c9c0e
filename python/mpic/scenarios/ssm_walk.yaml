name: ssm_walk
description: >-
  Speed and separation monitoring (ISO/TS 15066 5.5.4): the arm runs a rectangle in free space while a person walks
  toward it at 1 m/s from 2 m away, stands 0.35 m from the path's far side for 3 s and walks off. The protective
  separation distance (the person's speed taken as 1.6 m/s, reaction 0.3 s, a stop at 2 m/s², 0.2 m intrusion, 2 cm
  uncertainty) sets the speed limit, which falls to zero as the person comes close: the arm stops and waits, then
  resumes as they leave. A keep-out half-space holds the command 0.1 m from them.
figures: {"ssm": ssm}
robot: {urdf: ur5}  # tool frame, IK seed and plant friction: the arm's (mpic.robots)
task:
  origin: [0.45, 0.0, 0.15]
  path: {type: rectangle, corner: [-0.1, -0.06], length: 0.2, width: 0.12, v_max: 0.2, a_max: 1.0, j_max: 10.0}
  lead_in: 0.5
  tail: 3.0
plant: {surface: {enabled: false}}
controller:
  period: 0.002
  mpic: {impedance: {M: [5, 5, 5], D: [100, 100, 100], K: [500, 500, 500]}, Np: 10}
  adrc: {r0: 20, h0: 0.1, omega0: 90}
  ssm: {reaction_time: 0.3, stop_deceleration: 2.0, intrusion: 0.2, uncertainty: 0.02, keep_out: 0.1}
people:
  - {points: [[0.0, 2.1, 0.0, 0.0], [1.75, 0.45, 0.0, 0.0], [4.75, 0.45, 0.0, 0.0], [6.5, 2.1, 0.0, 0.0]]}
laws: [mpic]
