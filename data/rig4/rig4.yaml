# A small underactuated cable robot as a lab would describe it (the nominal model): a 2 kg plate
# hangs from 4 cables of about 1.6 m that run over swivel pulleys at the top corners of a
# 1.6 m x 1.2 m frame. Motion capture tracks the plate (pose at 100 Hz) and the 4 winch motors
# give a current proxy of the tensions. data/rig4/README.md says how the bundled record
# (rig4_measured.csv) was made and what is hidden in it; this file is what the lab believes.
#
#  - frame and plate: the lab's drawing (m); the pulley exits are the anchors at the homing pose.
#  - cable: 1.5 mm braided Dyneema, EA 2.0e4 N and 1.5 g/m (datasheet order of magnitude).
#  - pulleys: 15 mm radius, swivelling about the vertical through the anchor.
#  - plate: 0.30 x 0.20 x 0.02 m aluminium plate with its hardware, 2.0 kg; inertia of the
#    plate about its centroid (m (b^2 + c^2) / 12, ...).
#  - lengths: from inverse statics at the homing pose (the winch encoders are zeroed there).
#  - tension proxy: motor current, 0.5 A per N of cable tension through the drum and gearbox,
#    0.12 A at zero load (no-load current), per the motor datasheet.
format: cdpm-case/1
name: Small 4-cable rig (2 kg plate on swivel pulleys), free swing after a release
source: cdpm data/rig4 (a realistic lab rig made up for the project; see data/rig4/README.md)
gravity: [0, 0, -9.81]

end_effector:
  type: rigid_body
  mass: 2.0                              # kg
  inertia: [0.00673, 0.01507, 0.02167]   # kg m^2, plate 0.30 x 0.20 x 0.02 m about its centroid
  pose: [0.0, 0.0, 0.60, 0.0, 0.0, 0.0]  # m, rad: the homing pose

cable_types:
  dyneema:
    EA: 2.0e4                            # N
    rho: 1.5e-3                          # kg/m

cables:
  - name: c1
    type: dyneema
    anchor: [0.80, 0.60, 2.00]
    attachment: [0.15, 0.10, 0.01]
    pulley: {radius: 0.015, axis: [0, 0, 1]}
  - name: c2
    type: dyneema
    anchor: [-0.80, 0.60, 2.00]
    attachment: [-0.15, 0.10, 0.01]
    pulley: {radius: 0.015, axis: [0, 0, 1]}
  - name: c3
    type: dyneema
    anchor: [-0.80, -0.60, 2.00]
    attachment: [-0.15, -0.10, 0.01]
    pulley: {radius: 0.015, axis: [0, 0, 1]}
  - name: c4
    type: dyneema
    anchor: [0.80, -0.60, 2.00]
    attachment: [0.15, -0.10, 0.01]
    pulley: {radius: 0.015, axis: [0, 0, 1]}

discretization:
  nodes: 11
  scheme: quasi_static                   # 6 g of cable on a 2 kg plate: the cables follow their
                                         # static shapes (docs/models.md); the bundled record was
                                         # made with the full dynamic scheme at 21 nodes

effects:
  sensor_gain: {T1: 0.5, T2: 0.5, T3: 0.5, T4: 0.5}      # A/N, motor current per N of tension
  sensor_bias: {T1: 0.12, T2: 0.12, T3: 0.12, T4: 0.12}  # A, no-load current

initial_state:
  equilibrium: true
  pose: [0.02131, -0.01192, 0.60029, 0.05029, 0.06451, -0.03586]  # m, rad: held there (mean of 1 s of mocap), let go at t = 0
  velocity: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]

simulation:
  t_end: 20.0
  output_dt: 0.01
  integrator: auto
  rtol: 1.0e-7
  atol: 1.0e-9
