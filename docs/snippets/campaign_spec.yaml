scenario: rectangle_hri
seed: 0
duration: 4.0                       # simulated seconds per episode
law: mpic
set: {controller.mpic.Np: 15}                               # the same in every episode
fields:                                                     # drawn per episode
  plant.tool.mass: {uniform: [0.6, 1.4], scale: true}       # scale: times the scenario's own value
  controller.mpic.impedance.K[0]: {log_uniform: [100, 2000]}
  controller.adrc.omega0: {choice: [60, 90, 120]}
pushes: {count: {integer: [0, 2]}, force: {uniform: [0, 150]}, up_share: 0.2, start: {uniform: [0.2, -0.6]}}
bound: {offset: {uniform: [-0.02, 0.06]}}                   # < 0: the arm starts outside it
wall: {travel: {uniform: [0, 0.04]}, speed: {uniform: [0.01, 0.15]}}  # the bound closing in and opening again
faults: {probability: 0.5, duration: {uniform: [0.002, 0.2]}}
impedance: {count: {integer: [0, 2]}, in_phase: 0.5}       # impedance changes while it runs
record: [max_tcp_speed_mps, max_tcp_position_excess_m]      # summary fields kept (default: all)
