name: stiffness_sweep
description: >-
  The impedance and the observer swept under one 40 N push into the bound: K_x, K_y log-uniform 100-2000 N/m,
  D_x, D_y log-uniform 20-400 N s/m, ESO bandwidth omega0 uniform 40-150 rad/s. Which settings keep the arm at
  the bound, and how fast it moves.
scenario: rectangle_hri
seed: 0
episodes: 200
duration: 3.0
law: mpic
set:
  bounds.position_upper: [0.0, .inf, .inf]
  human: [{type: ramp, start: 1.0, duration: 1.2, rise: 0.2, force: [40.0, 0.0, 0.0]}]
fields:
  controller.mpic.impedance.K[0]: {log_uniform: [100, 2000]}
  controller.mpic.impedance.K[1]: {log_uniform: [100, 2000]}
  controller.mpic.impedance.D[0]: {log_uniform: [20, 400]}
  controller.mpic.impedance.D[1]: {log_uniform: [20, 400]}
  controller.adrc.omega0: {uniform: [40, 150]}
