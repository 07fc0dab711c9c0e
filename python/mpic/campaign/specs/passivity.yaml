name: passivity
description: >-
  Passivity at the human port, randomized: the HRI rectangle with 0-3 impedance changes (K_x, K_y log-uniform
  100-2000 N/m, D_x, D_y log-uniform 20-200 N s/m, each reached over 0-0.5 s), 0-2 pushes of 0-60 N in any
  direction, and a position bound on x or y that closes in as a wall by 0-4 cm (preview over the horizon). The
  invariants ok_port (the person's work on the arm >= -(E(0) + T(0)) - 0.01 J every cycle, on the plant) and
  ok_tank_level check the energy tank.
scenario: rectangle_hri
seed: 0
episodes: 200
duration: 4.0
law: mpic
impedance:
  count: {integer: [0, 3]}
  stiffness: {log_uniform: [100, 2000]}
  damping: {log_uniform: [20, 200]}
  ramp: {uniform: [0.0, 0.5]}
  start: {uniform: [0.2, -0.3]}
  axes: [0, 1]
pushes:
  count: {integer: [0, 2]}
  force: {uniform: [0, 60]}
  up_share: 0.0
  kinds: [step, ramp, bump]
  start: {uniform: [0.2, -0.6]}
  duration: {uniform: [0.2, 1.5]}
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
