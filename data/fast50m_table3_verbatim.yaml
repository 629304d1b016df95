# FAST 50 m scaled model with Table 3 of Du et al. 2012 EXACTLY as extracted.
#
# Table 3 as extracted pairs pulley j with attachment point j. Read that way the pose q1 is
# NOT statically feasible: with straight cables the tensions of cables 1, 3 and 5 come out near
# -1.3 kN (in every X-Y-Z Euler reading tried), and with elastic catenaries no equilibrium
# exists (cables 1, 3, 5 slack). This file is kept on purpose: the statics must reject it with a
# clear "infeasible" message naming the slack cables. The project's working case, with the
# pairing of ../shared/spec/cases.md section 2, is fast50m.yaml.
#
# Everything else is as in fast50m.yaml: Du et al. Table 2 (EA, rho, mass, inertia), Sec. 5.2
# (q1, q2, 21 nodes, the 10 s line motion and 14 s duration), elastic-catenary statics.
format: cdpm-case/1
name: FAST 50 m scaled model, Table 3 verbatim (infeasible at q1)
source: >-
  Du, Bao, Cui, Yang, Finite Elements in Analysis and Design 2012, Sec. 5.2, Tables 2-3
  exactly as extracted (pulley j with attachment row j; elastic-catenary statics: cdpm cases.md)
gravity: [0, 0, -9.8]                    # m/s^2, Du et al. Sec. 5.2: 9.8 m/s^2 along -z

end_effector:
  type: rigid_body
  mass: 120.0                            # kg, Table 2
  inertia: [33.97, 33.97, 54.34]         # kg m^2, Table 2: diag(33.97, 33.97, 54.34)
  pose: [1.00, 1.00, 15.00, 0.0816, -0.0813, 3.108]   # q1, Sec. 5.2

cable_types:
  fast50m:
    EA: 2.39e6                           # N, Table 2
    rho: 0.14                            # kg/m, Table 2

cables:                                  # Table 3 row j: pulley j and attachment j
  - name: c1
    type: fast50m
    anchor: [-24.853, 0.016, 20.987]
    attachment: [0.091, 0.517, -0.140]   # Table 3 row 1
  - name: c2
    type: fast50m
    anchor: [-12.474, -21.492, 21.012]
    attachment: [-0.175, 0.109, 0.406]   # Table 3 row 2
  - name: c3
    type: fast50m
    anchor: [12.375, -21.519, 20.984]
    attachment: [-0.493, -0.179, -0.140] # Table 3 row 3
  - name: c4
    type: fast50m
    anchor: [24.777, 0.006, 20.986]
    attachment: [-0.007, -0.206, 0.406]  # Table 3 row 4
  - name: c5
    type: fast50m
    anchor: [12.368, 21.490, 20.990]
    attachment: [0.402, -0.337, -0.140]  # Table 3 row 5
  - name: c6
    type: fast50m
    anchor: [-12.449, 21.500, 20.986]
    attachment: [0.182, 0.097, 0.406]    # Table 3 row 6

discretization:
  nodes: 21                              # Sec. 5.2
  scheme: du2012

effects:
  cable_sag: {weight_factor: 1.0}        # elastic-catenary statics (cases.md section 2)

drive:
  pose_path:                             # q(t) = q1 + (q2 - q1) t / 10, then rest at q2
    waypoints:
      - [0.0, [1.00, 1.00, 15.00, 0.0816, -0.0813, 3.108]]    # q1
      - [10.0, [2.00, 2.00, 16.00, 0.176, -0.174, 3.120]]     # q2
      - [14.0, [2.00, 2.00, 16.00, 0.176, -0.174, 3.120]]     # q2 (rest)
    statics: catenary

initial_state:
  equilibrium: true                      # "no pose error at the initial instant"

simulation:
  t_end: 14.0                            # s, T = 14 s (Sec. 5.2)
  output_dt: 0.01
  integrator: auto
  rtol: 1.0e-6
  atol: 1.0e-9
