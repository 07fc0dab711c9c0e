name: contact_wall
description: >-
  The tool driven at 0.1 m/s along +x into a rigid plate, the reference running 30 mm on into it. The first
  milliseconds of the impact are physics (about v·sqrt(k·m_R)); after them the MPIC's prediction of the force with
  the stiffness it estimates holds the force its plan predicts within the force limit (80 N along x). Compare with
  controller.contact.enabled=false (the force held constant over the horizon).
figures: {"contact": contact}
robot: {urdf: ur5}
task:
  origin: [0.45, 0.0, 0.15]
  path: {type: line, start: [-0.03, 0.0], end: [0.03, 0.0], v_max: 0.1, a_max: 1.0, j_max: 20.0}
  lead_in: 0.3
  tail: 1.0
plant:
  surface: {enabled: false}
  obstacle: {enabled: true, offset: [0.0, 0.0, 0.0], normal: [-1, 0, 0], stiffness: .inf}
controller:
  period: 0.002
  mpic:
    impedance: {M: [5, 5, 5], D: [200, 200, 200], K: [5000, 5000, 5000]}
    Np: 10
    constraints: {force_limit: [80.0, .inf, .inf]}
  adrc: {r0: 20, h0: 0.1, omega0: 90}
  contact: {stiffness_prior: 10000.0}  # a contact is expected here: predict with 10 kN/m until the estimate is trusted
laws: [mpic]
quick: {task.tail: 0.5}
