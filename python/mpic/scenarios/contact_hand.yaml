name: contact_hand
description: >-
  The tool driven at 0.2 m/s along +x into a person's hand, a 0.6 kg plate behind a 5 kN/m spring (ISO/TS 15066
  models the hand as one), the reference running 50 mm on into it. The MPIC predicts the contact force over its
  horizon with the stiffness and damping it estimates from the contact (controller.contact), and holds the force it
  predicts on its plan within the force limit along x (mpic.constraints.force_limit, 40 N). Compare with
  controller.contact.enabled=false: the force held constant over the horizon, the limit cannot be planned for.
figures: {"contact": contact, "force": force}
robot: {urdf: ur5}
task:
  origin: [0.45, 0.0, 0.15]
  path: {type: line, start: [-0.05, 0.0], end: [0.05, 0.0], v_max: 0.2, a_max: 2.0, j_max: 40.0}
  lead_in: 0.3
  tail: 1.0
plant:
  surface: {enabled: false}
  obstacle: {enabled: true, offset: [0.0, 0.0, 0.0], normal: [-1, 0, 0], stiffness: 5000.0, damping: 20.0}
controller:
  period: 0.002
  mpic:
    impedance: {M: [5, 5, 5], D: [200, 200, 200], K: [2000, 2000, 2000]}
    Np: 10
    constraints: {force_limit: [40.0, .inf, .inf]}
  adrc: {r0: 20, h0: 0.1, omega0: 90}
  contact: {stiffness_prior: 10000.0}  # a contact is expected here: predict with 10 kN/m until the estimate is trusted
laws: [mpic]
quick: {task.tail: 0.5}
