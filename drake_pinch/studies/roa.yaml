# Region of attraction: from which starts does the controller reach a static grasp?
# The paper's start is h1 - h2 = 8 mm (contacts at +-4 mm about the COM) and
# phi2(0) - phi1(0) = 95 deg; its Section 6 runs start there only. Here the start sweeps the
# contact height difference h1 - h2 (zipped: h1 = -h2) and the initial relative orientation
# phi2(0) - phi1(0) (zipped with phi1(0) = -(phi2(0) - phi1(0))/2, the paper's symmetric split),
# on the parallel object and the half-disk, with gamma_s = 0. 2 x 13 x 16 = 416 hydroelastic
# runs: 3 s on the parallel object (it rests after ~1 s from the paper's start), 8 s on the
# half-disk (from far starts it took up to 3.7 s to rest and 4.4 s to meet every relation; at
# 3 s 63 of its 148 reachable starts were still moving). The object is the last axis, so that a
# sweep cut short holds both objects at the same starts.
name: roa
study: roa
description: "region of attraction: contact height difference x initial relative orientation"
base: paper-parallel
set:
  simulation.backend: hydroelastic
  controller.gamma.gamma_deg: 0.0
axes:
  - zip:
      - {path: "initial.contact_heights[0]", linspace: {start: -0.012, stop: 0.012, num: 13}}
      - {path: "initial.contact_heights[1]", linspace: {start: 0.012, stop: -0.012, num: 13}}
  - zip:
      - {path: initial.relative_orientation_deg, linspace: {start: 25.0, stop: 175.0, num: 16}}
      - {path: initial.phi1_deg, linspace: {start: -12.5, stop: -87.5, num: 16}}
  - zip:
      - {path: object.shape, values: [parallel, halfdisk]}
      - {path: simulation.duration, values: [3.0, 8.0]}
