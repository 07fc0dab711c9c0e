name: push_sweep
description: >-
  One push straight into the bound (x, at the scenario's p_x <= 0.01 m) of 0-150 N, held 1 s from t = 1 s: how
  far the arm goes past the bound and how fast it moves, against the force. No faults, the tool as modelled.
scenario: rectangle_hri
seed: 0
episodes: 200
duration: 3.0
law: mpic
set:
  bounds.position_upper: [0.0, .inf, .inf]
pushes:
  count: {integer: [1, 1]}
  force: {uniform: [0, 150]}
  direction: [1, 0, 0]
  kinds: [ramp]
  start: {uniform: [1.0, 1.0]}
  duration: {uniform: [1.0, 1.0]}
  rise: 0.2
