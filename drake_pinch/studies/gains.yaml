# The two gains of eq. (11): joint damping k_v x desired grasp force f_d on the
# parallel object from the paper's start (contacts at +-4 mm, phi2(0) - phi1(0) = 95 deg),
# gamma_s = 0: 6 x 6 hydroelastic runs of 3 s. The paper's gains are k_v = 0.005 N m s/rad and
# f_d = 4 N.
name: gains
study: gains
description: "k_v x f_d: settling time and peak force angle"
base: paper-parallel
set:
  simulation.backend: hydroelastic
  simulation.duration: 3.0
  controller.gamma.gamma_deg: 0.0
axes:
  - {path: controller.k_v, logspace: {start: 0.001, stop: 0.025, num: 6}}
  - {path: controller.f_d, linspace: {start: 1.0, stop: 6.0, num: 6}}
