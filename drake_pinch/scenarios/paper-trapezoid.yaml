# Trapezoid, small base 0.02 m toward the finger bases, side angles 15/10 deg; Figs. 2-4
# Section 6 of Psomopoulou et al. (Robotica 2018): f_d = 4 N, k_v = 0.005 N m s/rad,
# phi2(0) - phi1(0) = 95 deg, theta_o(0) = 0, 2 N initial normal force per tip.
# Every field left out takes the default documented in drake_pinch/scenario.py.
name: paper-trapezoid
description: "Trapezoid, small base 0.02 m toward the finger bases, side angles 15/10 deg; Figs. 2-4"
object:
  shape: trapezoid
controller:
  gamma:
    kind: constant
    gamma_deg: 0.0
