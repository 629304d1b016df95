# FAST 50 m scaled model, initial pose error (Du et al. 2012, Sec. 5.2, Fig. 10).
#
# The cable lengths are planned by inverse statics for a line motion from the MEASURED start
# pose q1 to q3 in 10 s (then rest until 14 s), while the body REALLY starts at
# q10 = (1.02, 1.02, 15.02, 0.0816, -0.0813, 3.108). The case expresses this with
# end_effector.pose = q1 (the planning pose) and initial_state.pose_offset = q10 - q1
# = [0.02, 0.02, 0.02, 0, 0, 0]. The paper reports vibration amplitudes of about 35 mm and
# 80e-3 rad, decaying very slowly.
#
# Where the numbers come from: q1, q3, q10 and the motion: Du et al. Sec. 5.2; EA, rho, mass,
# inertia: Table 2; anchors and attachments: Table 3 with the pairing of
# ../shared/spec/cases.md section 2 (as in fast50m.yaml); 21 nodes: Sec. 5.2; elastic-catenary
# statics: the project's choice (the paper's static model, its Ref. [7], is not in the seeds).
format: cdpm-case/1
name: FAST 50 m scaled model, initial pose error, line motion q1 -> q3
source: >-
  Du, Bao, Cui, Yang, Finite Elements in Analysis and Design 2012, Sec. 5.2 (initial pose
  error, q1 -> q3, real start q10), Tables 2-3
  (pulley/attachment pairing and elastic-catenary statics: cdpm cases.md section 2)
gravity: [0, 0, -9.8]                    # m/s^2, Du et al. Sec. 5.2: 9.8 m/s^2 along -z

end_effector:
  type: rigid_body
  mass: 120.0                            # kg, Table 2
  inertia: [33.97, 33.97, 54.34]         # kg m^2, Table 2: diag(33.97, 33.97, 54.34)
  pose: [1.00, 1.00, 15.00, 0.0816, -0.0813, 3.108]   # q1, the measured start (Sec. 5.2)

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
  scheme: lumped                         # the 2 cm start error slackens cables 4-6 at t = 0:
                                         # the du2012 scheme does not survive slack; see docs/models.md

effects:
  cable_sag: {weight_factor: 1.0}        # elastic-catenary statics (cases.md section 2)

drive:
  pose_path:                             # planned: q1 -> q3 in 10 s, then rest at q3
    waypoints:
      - [0.0, [1.00, 1.00, 15.00, 0.0816, -0.0813, 3.108]]    # q1
      - [10.0, [2.50, 1.50, 16.2, 0.135, -0.263, 3.121]]      # q3
      - [14.0, [2.50, 1.50, 16.2, 0.135, -0.263, 3.121]]      # q3 (rest)
    statics: catenary

initial_state:
  equilibrium: true                      # cables at rest on their catenaries for L_j(0) ...
  pose_offset: [0.02, 0.02, 0.02, 0, 0, 0]   # ... but the body at q10 = q1 + this offset

simulation:
  t_end: 14.0                            # s, T = 14 s (Sec. 5.2)
  output_dt: 0.01
  integrator: auto
  rtol: 1.0e-6
  atol: 1.0e-9
