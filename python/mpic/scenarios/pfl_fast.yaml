name: pfl_fast
description: >-
  Power and force limiting (ISO/TS 15066 Annex A) on a fast pick-and-place rectangle in free space: a person's chest
  may be met along +x, so the command's speed along +x is held to v_max = F_T / sqrt(mu k) with the arm's
  effective mass along x from the model every cycle; a 4 kg part in the gripper raises that mass. The configured
  speed limit is 1 m/s, so PFL is the limit that binds. The energy tank is off here: with it, the reference that
  outruns the PFL-limited command waits once the spring it stretches holds what the tank can pay, and the command
  then stays at 0.78 of the PFL speed instead of at it (docs/passivity.md).
figures: {"pfl": pfl}
robot: {urdf: ur5}  # tool frame, IK seed and plant friction: the arm's (mpic.robots)
task:
  origin: [0.45, 0.0, 0.15]
  path: {type: rectangle, corner: [-0.1, -0.06], length: 0.25, width: 0.12, v_max: 0.9, a_max: 6.0, j_max: 60.0}
  lead_in: 0.5
  tail: 0.5
plant: {surface: {enabled: false}, tool: {mass: 4.0, com: [0.0, 0.0, 0.1]}}
controller:
  period: 0.002
  mpic:
    impedance: {M: [5, 5, 5], D: [100, 100, 100], K: [500, 500, 500]}
    Np: 10
    constraints: {speed_limit: 1.0}
  adrc: {r0: 20, h0: 0.1, omega0: 90}
  pfl: {enabled: true, region: chest, direction: [1, 0, 0]}
  tank: {enabled: false}  # the PFL limit is the subject here (see the description)
laws: [mpic]
