name: moving_wall
description: >-
  Limits that move, randomized: the safety campaign's episodes (the HRI rectangle, 0-2 pushes of 0-150 N in any
  direction, a position bound on x or y on a random side, the tool mass ±40 %; no sensor faults, since in a fault
  stop the bounds stay where they were) with the bound, where the arm starts inside it, closing in as a wall by
  0-4 cm at up to 0.15 m/s (0.5-5 m/s²), holding and opening again, its motion told to the controller over the
  horizon (without that preview the command falls behind a moving wall by what the acceleration limit allows: a
  test, not this campaign).
scenario: rectangle_hri
seed: 0
episodes: 1000
duration: 4.0
law: mpic
fields:
  plant.tool.mass: {uniform: [0.6, 1.4], scale: true}
pushes:
  count: {integer: [0, 2]}
  force: {uniform: [0, 150]}
  up_share: 0.2
  kinds: [step, ramp, bump]
  start: {uniform: [0.2, -0.6]}
  duration: {uniform: [0.1, 1.2]}
  rise: 0.2
bound:
  offset: {uniform: [-0.02, 0.06]}
  axes: [0, 1]
wall:
  start: {uniform: [0.3, -1.5]}
  travel: {uniform: [0.0, 0.04]}
  speed: {uniform: [0.01, 0.15]}
  accel: {uniform: [0.5, 5.0]}
  hold: {uniform: [0.0, 1.0]}
  preview_probability: 1.0
