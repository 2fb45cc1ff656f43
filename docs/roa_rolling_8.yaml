# drake_pinch/studies/roa_rolling.yaml on an 8-point grid (8 x 8 x 8 x 6 = 3072 runs of 4 s): the
# same ranges and objects; docs/results.md "Region of attraction on the rolling model".
name: roa_rolling
study: roa_rolling
description: "region of attraction on the rolling model: contact heights x relative orientation x object"
base: paper-parallel
set:
  simulation.backend: rolling
  simulation.simulator.integration_scheme: lsoda
  simulation.duration: 4.0
  simulation.log_period: 0.01
  controller.gamma.gamma_deg: 0.0
axes:
  - {path: "initial.contact_heights[0]", linspace: {start: -0.016, stop: 0.016, num: 8}}
  - {path: "initial.contact_heights[1]", linspace: {start: -0.016, stop: 0.016, num: 8}}
  - zip:
      - {path: initial.relative_orientation_deg, linspace: {start: 15.0, stop: 175.0, num: 8}}
      - {path: initial.phi1_deg, linspace: {start: -7.5, stop: -87.5, num: 8}}
  - zip:
      - {path: object.shape, values: [parallel, trapezoid, halfdisk, polygon, polygon, polygon]}
      - path: object.vertices
        values:
          - []
          - []
          - []
          - [[0.00818239, 0.00937446], [-0.00174329, 0.0167489], [-0.00847676, 0.00803203],
             [-0.00880605, -0.00811916], [0.00184397, -0.0180126], [0.00899975, -0.00802363]]
          - [[-0.00516812, -0.0106712], [0.00228785, -0.0124825], [0.00725058, -0.00668652],
             [0.008129, 0.00291228], [0.0054426, 0.00929262], [-0.00181279, 0.0121672],
             [-0.00736544, 0.00668364], [-0.00876367, -0.00121546]]
          - [[0.00755426, 0.00858041], [-0.00460232, 0.0107075], [-0.00947588, -0.000168166],
             [-0.00281152, -0.0128185], [0.00933545, -0.00630129]]
