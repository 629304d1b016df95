# FAST 50 m scaled model, line motion q1 -> q2 (Du et al. 2012, Sec. 5.2).
#
# Where the numbers come from (../shared/spec/cases.md section 2):
#  - EA, rho, end-effector mass and inertia: Du et al. Table 2 (Poisson's ratio 0.3 is not
#    needed by any model here). The end-effector is a hemisphere shell of radius 0.5 m.
#  - pulley (anchor) and attachment coordinates: Du et al. Table 3, with the pulley/attachment
#    pairing of cases.md: the table as extracted pairs pulley j with attachment row j, which
#    leaves cables 1, 3 and 5 slack at q1 (see fast50m_table3_verbatim.yaml). The pairing below
#    is the one of all 720 that keeps every straight-cable tension positive and best balanced
#    over q1, q2, q3 and q10.
#  - poses q1, q2 and the motion (q1 -> q2 in T1 = 10 s, then rest, T = 14 s): Du et al. Sec. 5.2.
#  - 21 nodes per cable: Du et al. Sec. 5.2 ("Each cable is divided into 21 equal-distanced nodes").
#  - statics: the paper's static model (its Ref. [7]) is not in the seeds; the project uses
#    elastic-catenary inverse statics, hence cable_sag weight_factor 1 and pose_path statics
#    catenary.
#  - integrator settings: the project's choice (the paper integrates with RK4).
format: cdpm-case/1
name: FAST 50 m scaled model, line motion q1 -> q2
source: >-
  Du, Bao, Cui, Yang, Finite Elements in Analysis and Design 2012, Sec. 5.2, Tables 2-3
  (pulley/attachment pairing and elastic-catenary statics: cdpm cases.md section 2)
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

cables:                                  # anchors: Table 3 rows 1..6 in order;
                                         # attachments: the Table 3 row in the comment
  - name: c1
    type: fast50m
    anchor: [-24.853, 0.016, 20.987]
    attachment: [-0.007, -0.206, 0.406]  # Table 3 row 4
  - name: c2
    type: fast50m
    anchor: [-12.474, -21.492, 21.012]
    attachment: [0.091, 0.517, -0.140]   # Table 3 row 1
  - name: c3
    type: fast50m
    anchor: [12.375, -21.519, 20.984]
    attachment: [0.182, 0.097, 0.406]    # Table 3 row 6
  - name: c4
    type: fast50m
    anchor: [24.777, 0.006, 20.986]
    attachment: [-0.493, -0.179, -0.140] # Table 3 row 3
  - name: c5
    type: fast50m
    anchor: [12.368, 21.490, 20.990]
    attachment: [-0.175, 0.109, 0.406]   # Table 3 row 2
  - name: c6
    type: fast50m
    anchor: [-12.449, 21.500, 20.986]
    attachment: [0.402, -0.337, -0.140]  # Table 3 row 5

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
