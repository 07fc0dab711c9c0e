name: passivity
description: >-
  Passivity at the human port, randomized: the HRI rectangle for 6 s with 1-3 pushes of 10-50 N in any direction (none
  straight up) for 0.5-2 s; 2-6 impedance changes at random times (K_x, K_y log-uniform 100-2000 N/m, D_x, D_y
  log-uniform 20-200 N s/m, each reached over 0-0.5 s) and, with probability 0.7 for each push, the adversary's pair:
  the stiffness raised during the push and dropped after it, the way to pump energy into a person; a position bound on
  x or y that closes in as a wall by 0-4 cm (preview over the horizon). The invariants ok_port (the person's work on
  the arm >= -(E(0) + T(0)) - 0.01 J every cycle, on the plant) and ok_tank_level check the energy tank; compare with
  --set controller.tank.enabled=false.
scenario: rectangle_hri
seed: 0
episodes: 200
duration: 6.0
law: mpic
impedance:
  count: {integer: [2, 6]}
  stiffness: {log_uniform: [100, 2000]}
  damping: {log_uniform: [20, 200]}
  ramp: {uniform: [0.0, 0.5]}
  start: {uniform: [0.2, -0.3]}
  axes: [0, 1]
  in_phase: 0.7
pushes:
  count: {integer: [1, 3]}
  force: {uniform: [10, 50]}
  up_share: 0.0
  kinds: [step, ramp, bump]
  start: {uniform: [0.2, -0.6]}
  duration: {uniform: [0.5, 2.0]}
  rise: 0.2
bound:
  offset: {uniform: [0.0, 0.06]}
  axes: [0, 1]
wall:
  start: {uniform: [0.3, -1.5]}
  travel: {uniform: [0.0, 0.04]}
  speed: {uniform: [0.01, 0.15]}
  accel: {uniform: [0.5, 5.0]}
  hold: {uniform: [0.0, 1.0]}
  preview_probability: 1.0
