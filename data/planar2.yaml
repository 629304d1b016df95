# Planar 2-cable manipulator (Du et al. 2012, Sec. 5.1, Fig. 4, Table 1).
#
# A point mass B hangs from cable AB (anchor A fixed) and cable BC (C: the point where BC
# meets its pulley; the cable is pulled through the pulley at D). The paper's model keeps C
# fixed while the length of BC changes; its ADAMS comparison model (pulley radius 0.08 m) does
# not, which the paper says explains most of their 8 % difference: that is the `pulley` effect,
# off here as in the paper's own model.
#
# Where the numbers come from (../shared/spec/cases.md section 1):
#  - A, C, the rest position of B, EA, rho: Table 1; the problem is planar in the x-y plane,
#    so z = 0 everywhere; gravity g = [0, -9.8] (Sec. 5.1).
#  - nodes: AB 8, BC 11 (Sec. 5.1).
#  - drive: "the motion exerted on point D is dL(t) = 0.15 sin(0.8 pi t)" for 5 s (Sec. 5.1);
#    pulling D down shortens BC, hence amplitude -0.15 m at 0.4 Hz.
#  - mass m = 1.0 kg: NOT given by the paper (the extraction of Table 1 has no m; the text only
#    says relatively small values of EA and m were chosen). 1.0 kg is the project's choice; the
#    unstretched lengths follow from inverse statics at the rest position once m is fixed, and
#    the dynamics issue studies how the reported displacements depend on m.
#  - integrator settings: the project's choice.
format: cdpm-case/1
name: Planar 2-cable manipulator
source: >-
  Du, Bao, Cui, Yang, Finite Elements in Analysis and Design 2012, Sec. 5.1, Table 1
  (point mass m = 1.0 kg chosen by the project: the paper does not give it; cdpm cases.md section 1)
gravity: [0, -9.8, 0]                    # m/s^2, Sec. 5.1: g = [0, -9.8]

end_effector:
  type: point_mass
  mass: 1.0                              # kg, the project's choice (not in the paper; see above)
  pose: [0.00177, 0.50529, 0]            # m, rest position of B, Table 1

cable_types:
  planar:
    EA: 6.5973e4                         # N, Table 1
    rho: 0.204                           # kg/m, Table 1

cables:
  - name: AB
    type: planar
    anchor: [-1.0, 1.0, 0]               # m, point A, Table 1
    nodes: 8                             # Sec. 5.1
  - name: BC
    type: planar
    anchor: [2.0, 1.0, 0]                # m, pulley tangent point C, Table 1
    nodes: 11                            # Sec. 5.1

discretization:
  nodes: 11                              # default; both cables override it
  scheme: lumped                         # the cables go slack during the drive (whipping), which
                                         # the du2012 scheme does not survive (strain > 10 % at
                                         # t = 0.33 s, reported as a failure); see docs/models.md

effects: {}                              # the paper's model: no pulley, no damping

drive:
  sine:                                  # L_BC(t) = L_BC(0) - 0.15 sin(2 pi 0.4 t)
    - {cable: BC, amplitude: -0.15, frequency: 0.4}

initial_state:
  equilibrium: true                      # "in the initial state, the manipulator is in static equilibrium"

simulation:
  t_end: 5.0                             # s, Sec. 5.1
  output_dt: 0.01
  integrator: auto
  rtol: 1.0e-6
  atol: 1.0e-9
