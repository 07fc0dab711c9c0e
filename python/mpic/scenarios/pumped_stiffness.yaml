name: pumped_stiffness
description: >-
  The textbook way to pump energy into a person: a stiffness schedule in phase with the displacement. The tool held
  still in free space; a person pushes along +x with 5 N, and every 3 s harder, to 20 N for a second. While the arm is
  pushed out the stiffness along x rises from 250 to 1500 N/m (over 0.1 s), so the spring drives the arm back
  against the person's 20 N; once the push has eased it falls back to 250 N/m. Each cycle the person receives about
  0.5 J more than they put in. The energy tank (controller.tank, on by default) prices each step of the stiffness
  ramp at the displacement and stretches the ramp to what it can pay; compare with controller.tank.enabled=false.
figures: {"tank": tank}
robot: {urdf: ur5}
task:
  origin: [0.45, 0.0, 0.15]
  path: {type: line, start: [0.0, 0.0], end: [0.0, 0.001], v_max: 0.01, a_max: 0.1, j_max: 1.0}
  lead_in: 0.3
  tail: 16.5
plant:
  surface: {enabled: false}
controller:
  period: 0.002
  mpic: {impedance: {M: [5, 5, 5], D: [80, 200, 200], K: [250, 2000, 2000]}, Np: 10}
  adrc: {r0: 20, h0: 0.1, omega0: 90}
impedance_changes:
  - {time: 2.4, K: [1500, 2000, 2000], ramp: 0.1}
  - {time: 4.0, K: [250, 2000, 2000], ramp: 0.1}
  - {time: 5.4, K: [1500, 2000, 2000], ramp: 0.1}
  - {time: 7.0, K: [250, 2000, 2000], ramp: 0.1}
  - {time: 8.4, K: [1500, 2000, 2000], ramp: 0.1}
  - {time: 10.0, K: [250, 2000, 2000], ramp: 0.1}
  - {time: 11.4, K: [1500, 2000, 2000], ramp: 0.1}
  - {time: 13.0, K: [250, 2000, 2000], ramp: 0.1}
  - {time: 14.4, K: [1500, 2000, 2000], ramp: 0.1}
  - {time: 16.0, K: [250, 2000, 2000], ramp: 0.1}
human:
  - {type: ramp, start: 0.5, duration: 16.5, rise: 0.5, force: [5.0, 0.0, 0.0]}
  - {type: ramp, start: 1.5, duration: 2.0, rise: 0.5, force: [15.0, 0.0, 0.0]}
  - {type: ramp, start: 4.5, duration: 2.0, rise: 0.5, force: [15.0, 0.0, 0.0]}
  - {type: ramp, start: 7.5, duration: 2.0, rise: 0.5, force: [15.0, 0.0, 0.0]}
  - {type: ramp, start: 10.5, duration: 2.0, rise: 0.5, force: [15.0, 0.0, 0.0]}
  - {type: ramp, start: 13.5, duration: 2.0, rise: 0.5, force: [15.0, 0.0, 0.0]}
laws: [mpic]
quick: {task.tail: 13.5}
