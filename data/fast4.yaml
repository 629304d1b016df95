# Four-cable FAST prototype (Yao, Tang, Wang, Huang, IEEE/ASME Trans. Mechatronics 2010).
#
# Where the numbers come from (../shared/spec/cases.md section 3):
#  - towers: 4 on a circle of diameter D = 600 m at 0, 90, 180, 270 degrees, tops at h = 265 m
#    in the frame whose origin is the bottom of the reflector (Table I); the anchors are the
#    tower tops.
#  - feed: point mass m0 = 30 000 kg (Table I).
#  - cable: d = 40 mm, rho = 7.716 kg/m (Table I), breaking load 1460.8 kN.
#  - EA = 2.628e8 N: E ~ 2.09e11 Pa on a 40 mm section, which reproduces the theoretical
#    stiffness of Table IV with straight cables from the tower tops (cases.md section 3);
#    Table III's E = 1.6e11 Pa does not.
#  - workspace: the required workspace, the sphere crown of radius 160 m centred on the
#    reflector's centre (0, 0, 300), z from 140 m to 220 m (Yao's focal surface); criterion:
#    every tension positive and eta = max/min tension <= eta0 = 3 (Eqs. 15-17); tensions from
#    the parabolic sag model (Eqs. 1-8).
#  - pose z = 180 m on the axis: a point of Table IV's vertical line (140 m to 220 m).
#  - nodes 21: the project's choice (Yao uses static models only).
format: cdpm-case/1
name: FAST four-cable prototype
source: >-
  Yao, Tang, Wang, Huang, IEEE/ASME Trans. Mechatronics 2010, Tables I, IV, VI, VII
  (EA = 2.628e8 N chosen to reproduce Table IV: cdpm cases.md section 3)
gravity: [0, 0, -9.8]                    # m/s^2

end_effector:
  type: point_mass
  mass: 30000.0                          # kg, feed mechanism m0, Table I
  pose: [0, 0, 180]                      # m

cable_types:
  d40:
    EA: 2.628e8                          # N, cases.md: E ~ 2.09e11 Pa on a 40 mm section
                                         # reproduces Table IV; Table III's 1.6e11 Pa does not
    rho: 7.716                           # kg/m, Table I
    diameter: 0.040                      # m, Table I
    breaking_load: 1460.8e3              # N

cables:                                  # tower tops: (D/2 cos phi, D/2 sin phi, h)
  - {name: c1, type: d40, anchor: [300, 0, 265]}      # phi = 0
  - {name: c2, type: d40, anchor: [0, 300, 265]}      # phi = 90 degrees
  - {name: c3, type: d40, anchor: [-300, 0, 265]}     # phi = 180 degrees
  - {name: c4, type: d40, anchor: [0, -300, 265]}     # phi = 270 degrees

discretization:
  nodes: 21
  scheme: du2012

effects: {}                              # the workspace sweep picks its cable model below

workspace:
  layout: {type: towers, count: 4, diameter: 600, height: 265, phase: 0}   # Table I: D = 600 m, h = 265 m;
                                         # generates the anchors above (cdpm_workspace sweeps D and h)
  region:
    type: crown
    center: [0, 0, 300]                  # m, the reflector's centre
    radius: 160                          # m
    z_range: [140, 220]                  # m
    surface: true                        # the focal surface
  orientation: fixed                     # a point mass has none
  criteria:
    min_tension: 0.0                     # N, every tension positive
    max_tension_ratio: 3.0               # eta0, Table I / Eq. 17
    max_tension: 1460.8e3                # N, breaking load of the 40 mm cable
  cable_model: parabolic                 # Yao Eqs. 1-8
  sampling: random
  samples: 100000
  seed: 1
