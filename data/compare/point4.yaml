format: cdpm-case/1
name: point mass on four sagging cables (cdpm_compare test rig)
source: >
  cdpm's own small case for the dynamic comparison tests and the README case study: a 10 kg
  point mass under four 3.6 m cables (EA 5e3 N, 0.1 kg/m), five nodes per cable, so one run of
  5 s takes milliseconds. The drive (point4_lengths.csv) moves the mass for 2 s, then holds the
  lengths: forced motion, then free vibration.
gravity: [0, 0, -9.81]

end_effector:
  type: point_mass
  mass: 10.0
  pose: [0.1, 0.05, 0.0]

cable_types:
  rope:
    EA: 5.0e3
    rho: 0.1
    diameter: 0.005

cables:
  - {name: c1, type: rope, anchor: [2.0, 0.0, 3.0]}
  - {name: c2, type: rope, anchor: [0.0, 2.0, 3.0]}
  - {name: c3, type: rope, anchor: [-2.0, 0.0, 3.0]}
  - {name: c4, type: rope, anchor: [0.0, -2.0, 3.0]}

discretization:
  nodes: 5
  scheme: du2012

drive:
  lengths: point4_lengths.csv

simulation:
  t_end: 5.0
  output_dt: 0.01
  integrator: arkode_erk
  rtol: 1.0e-6
  atol: 1.0e-9
