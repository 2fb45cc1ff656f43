# Full disk of radius 0.02 m (the other reading of the curved object; alpha = 0 identically)
# Section 6 of Psomopoulou et al. (Robotica 2018): f_d = 4 N, k_v = 0.005 N m s/rad,
# phi2(0) - phi1(0) = 95 deg, theta_o(0) = 0, 2 N initial normal force per tip.
# Every field left out takes the default documented in drake_pinch/scenario.py.
name: paper-disk
description: "Full disk of radius 0.02 m (the other reading of the curved object; alpha = 0 identically)"
object:
  shape: disk
controller:
  gamma:
    kind: constant
    gamma_deg: 0.0
