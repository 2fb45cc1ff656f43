# Curved object: half-disk (D shape) radius 0.02 m, flat side to finger 1; Figs. 2-16
# Section 6 of Psomopoulou et al. (Robotica 2018): f_d = 4 N, k_v = 0.005 N m s/rad,
# phi2(0) - phi1(0) = 95 deg, theta_o(0) = 0, 2 N initial normal force per tip.
# Every field left out takes the default documented in drake_pinch/scenario.py.
name: paper-halfdisk
description: "Curved object: half-disk (D shape) radius 0.02 m, flat side to finger 1; Figs. 2-16"
object:
  shape: halfdisk
controller:
  gamma:
    kind: constant
    gamma_deg: 0.0
