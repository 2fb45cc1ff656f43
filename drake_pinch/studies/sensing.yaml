# What sampling and quantisation do to Section 6 (issues 8, 9): the controller sampled with a
# zero-order hold at 1-10 ms, on encoders of 0 (exact) to 0.5 deg, joint velocities differenced
# from the sampled angles and low-passed at 50 Hz (drake_pinch/digital.py), on the parallel
# object at gamma_s = 45 deg (where phi2 - phi1 -> gamma_s itself, eq. 27 with phi0 = 0):
# 4 x 4 hydroelastic runs of 3 s at a 1 ms plant step. The prototype's loop is 1 ms, 0.0167 deg.
name: sensing
study: sensing
description: "control period x encoder resolution: orientation error and chatter"
base: paper-parallel
set:
  simulation.backend: hydroelastic
  simulation.duration: 3.0
  simulation.plant.time_step: 0.001
  controller.gamma.gamma_deg: 45.0
  digital.velocity_estimate: true
  digital.velocity_cutoff_hz: 50.0
axes:
  - {path: digital.sample_period, values: [0.001, 0.002, 0.005, 0.01]}
  - {path: digital.encoder_resolution_deg, values: [0.0, 0.0167, 0.1, 0.5]}
