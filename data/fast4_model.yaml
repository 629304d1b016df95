# 1:400 similarity model of the four-cable FAST prototype (Yao et al. 2010, Table III; the
# stiffness measurements of Table V are compared against this case).
#
# Where the numbers come from (Yao Table III, ../shared/spec/cases.md section 3):
#  - towers: circle of diameter D = 1.5 m at 0, 90, 180, 270 degrees, height h = 0.6625 m
#    (length scale 1:400).
#  - cable: rho = 0.024723 kg/m, the counterweight cable included (density scale 1:400);
#    force-cable diameter 0.1 mm.
#  - feed: 0.1875 kg (mass scale 1:160000).
#  - EA = 2.628e8 N / 160000 = 1642.5 N: the prototype's EA (see fast4.yaml) at the EA scale
#    1:160000 (Yao Eq. 27: stiffness scale 1:400 = EA scale / length scale).
#  - pose and workspace: those of fast4.yaml scaled by 1/400 (z = 180 m -> 0.45 m; crown centre
#    300 m -> 0.75 m, radius 160 m -> 0.4 m, z from 140-220 m -> 0.35-0.55 m).
#  - no breaking load is given for the model cable, so no max_tension criterion.
#  - nodes 21: the project's choice.
format: cdpm-case/1
name: FAST four-cable 1:400 similarity model
source: >-
  Yao, Tang, Wang, Huang, IEEE/ASME Trans. Mechatronics 2010, Table III (model dimensions),
  Table V (measured stiffness); EA from the prototype's 2.628e8 N at scale 1:160000 (cdpm cases.md section 3)
gravity: [0, 0, -9.8]                    # m/s^2

end_effector:
  type: point_mass
  mass: 0.1875                           # kg, Table III
  pose: [0, 0, 0.45]                     # m, 180 m / 400

cable_types:
  model:
    EA: 1642.5                           # N, 2.628e8 / 160000 (EA scale 1:160000)
    rho: 0.024723                        # kg/m, Table III (counterweight cable included)
    diameter: 0.0001                     # m, force cable 0.1 mm, Table III

cables:                                  # tower tops: (D/2 cos phi, D/2 sin phi, h)
  - {name: c1, type: model, anchor: [0.75, 0, 0.6625]}     # phi = 0
  - {name: c2, type: model, anchor: [0, 0.75, 0.6625]}     # phi = 90 degrees
  - {name: c3, type: model, anchor: [-0.75, 0, 0.6625]}    # phi = 180 degrees
  - {name: c4, type: model, anchor: [0, -0.75, 0.6625]}    # phi = 270 degrees

discretization:
  nodes: 21
  scheme: du2012

effects: {}

workspace:
  layout: {type: towers, count: 4, diameter: 1.5, height: 0.6625, phase: 0}   # Table III: D = 1.5 m, h = 0.6625 m;
                                         # generates the anchors above (cdpm_workspace sweeps D and h)
  region:
    type: crown
    center: [0, 0, 0.75]                 # m, 300 m / 400
    radius: 0.4                          # m, 160 m / 400
    z_range: [0.35, 0.55]                # m, 140-220 m / 400
    surface: true
  orientation: fixed
  criteria:
    min_tension: 0.0                     # N
    max_tension_ratio: 3.0               # eta0, dimensionless: the same as the prototype
  cable_model: parabolic
  sampling: random
  samples: 100000
  seed: 1
