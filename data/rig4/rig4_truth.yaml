# The rig of data/rig4/rig4_measured.csv: data/rig4/rig4.yaml with its hidden effects, as
# scripts/make_rig4_record.py simulated it. For reference only: never the diagnosis's input.
format: cdpm-case/1
name: 'rig4: the rig itself (hidden effects; made by scripts/make_rig4_record.py)'
source: cdpm data/rig4 (a realistic lab rig made up for the project; see data/rig4/README.md)
gravity:
- 0
- 0
- -9.81
end_effector:
  type: rigid_body
  mass: 2.0
  inertia:
  - 0.00673
  - 0.01507
  - 0.02167
  pose:
  - 0.0
  - 0.0
  - 0.6
  - 0.0
  - 0.0
  - 0.0
cable_types:
  dyneema:
    EA: 2.0e4
    rho: 0.0015
cables:
- name: c1
  type: dyneema
  anchor:
  - 0.8
  - 0.6
  - 2.0
  attachment:
  - 0.15
  - 0.1
  - 0.01
  pulley:
    radius: 0.015
    axis:
    - 0
    - 0
    - 1
- name: c2
  type: dyneema
  anchor:
  - -0.8
  - 0.6
  - 2.0
  attachment:
  - -0.15
  - 0.1
  - 0.01
  pulley:
    radius: 0.015
    axis:
    - 0
    - 0
    - 1
- name: c3
  type: dyneema
  anchor:
  - -0.8
  - -0.6
  - 2.0
  attachment:
  - -0.15
  - -0.1
  - 0.01
  pulley:
    radius: 0.015
    axis:
    - 0
    - 0
    - 1
- name: c4
  type: dyneema
  anchor:
  - 0.8
  - -0.6
  - 2.0
  attachment:
  - 0.15
  - -0.1
  - 0.01
  pulley:
    radius: 0.015
    axis:
    - 0
    - 0
    - 1
discretization:
  nodes: 21
  scheme: du2012
effects:
  sensor_gain:
    T1: 0.5
    T2: 0.55
    T3: 0.5
    T4: 0.5
  sensor_bias:
    T1: 0.12
    T2: 0.12
    T3: 0.12
    T4: 0.12
  body_damping:
    translational:
    - 0.12
    - 0.12
    - 0.0
    rotational:
    - 0.0
    - 0.0
    - 0.0
  length_offset:
    L3: 0.001
initial_state:
  equilibrium: true
  pose:
  - 0.03
  - -0.02
  - 0.6
  - 0.0
  - 0.0
  - 0.0
  velocity:
  - 0.0
  - 0.0
  - 0.0
  - 0.0
  - 0.0
  - 0.0
simulation:
  t_end: 20.0
  output_dt: 0.01
  integrator: cvode_bdf
  rtol: 1.0e-09
  atol: 1.0000000000000001e-11
