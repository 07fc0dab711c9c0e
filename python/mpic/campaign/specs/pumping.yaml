name: pumping
description: >-
  The pumped stiffness randomized: the pumped_stiffness scenario (K_x 250 <-> 1500 N/m in phase with a person's
  5-20 N push, every 3 s) with the impedance's mass and damping along x, the tool's mass, the observer's bandwidth
  and the tank's initial energy drawn per episode. Without the tank (--set controller.tank.enabled=false) the person
  gets out more than E(0) + T(0); with it, ok_port holds.
scenario: pumped_stiffness
seed: 0
episodes: 100
duration: 11.0
law: mpic
fields:
  controller.mpic.impedance.M[0]: {uniform: [2.0, 10.0]}
  controller.mpic.impedance.D[0]: {log_uniform: [40, 160]}
  plant.tool.mass: {uniform: [0.6, 1.4], scale: true}
  controller.adrc.omega0: {uniform: [60, 120]}
  controller.tank.initial: {uniform: [0.1, 0.9]}
