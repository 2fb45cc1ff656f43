# What the controller does not know: the object's mass and shape, the friction and
# the tip modulus. Eight seeded random convex polygons (5-8 vertices, 16-22 mm wide, so the
# fingers 20 mm apart squeeze them, 24-40 mm tall) x a Latin hypercube of 8 (mass, friction,
# modulus) triples: 64 hydroelastic runs of 3 s at the paper's start and gamma_s = 0. The
# controller (eq. 11-12) uses none of these numbers.
name: robustness
study: robustness
description: "object mass, friction, tip modulus and random convex polygons"
base: paper-parallel
set:
  object.shape: polygon
  simulation.backend: hydroelastic
  simulation.duration: 3.0
  controller.gamma.gamma_deg: 0.0
axes:
  - path: object.vertices
    random_polygon: {num: 8, seed: 1, vertices: [5, 8], half_width: [0.008, 0.011],
                     half_height: [0.012, 0.02]}
  - latin_hypercube:
      num: 8
      seed: 2
      ranges:
        object.mass: [0.01, 0.2]
        tips.friction: [0.2, 1.5]
        tips.hydroelastic_modulus: [1.0e5, 1.0e6]
