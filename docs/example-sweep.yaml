name: example
description: gamma_s x initial contact heights on the parallel object
base: paper-parallel                # a preset, or a scenario file (relative to the SPEC)
set:                                # fields every run shares
  simulation.duration: 1.0
axes:                               # the runs are the product of these axes
  - {path: controller.gamma.gamma_deg, values: [0, 20]}
  - zip:                            # equal-length axes stepped together
      - {path: "initial.contact_heights[0]", linspace: {start: 0.002, stop: 0.004, num: 2}}
      - {path: "initial.contact_heights[1]", linspace: {start: -0.002, stop: -0.004, num: 2}}
