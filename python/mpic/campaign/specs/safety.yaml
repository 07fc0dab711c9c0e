name: safety
description: >-
  The safety campaign of "Safety below the command": the HRI rectangle with 0-2 pushes of 0-150 N in any
  direction (one in five straight up) at any time, a position bound on a random axis and side from 2 cm behind
  the start (the arm starts outside it) to 6 cm ahead, the tool mass ±40 %, and in half the episodes one sensor
  fault (F/T NaN, inf, spike, stuck; a joint offset or frozen joint readings) of 2-200 ms.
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
faults:
  probability: 0.5
  start: {uniform: [0.5, -0.5]}
  duration: {uniform: [0.002, 0.2]}
  spike: {uniform: [250, 450]}
  offset: {uniform: [0.05, 6.283185307179586]}
