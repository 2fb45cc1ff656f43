# Section 7: the prototype hand holding the styrene-foam sphere (Table V), Fig. 20
# Psomopoulou et al. (Robotica 2018), Section 7: two 4-DOF fingers (Table III), silicone tips
# r = 0.015 m, f_d = 1 N, k_v = 0.008 N m s/rad, joint 1 held by a PD (0.9, 0.008), gravity on,
# a 1 kHz loop on 0.0167 deg encoders and motors saturating at 0.257 N m x 5.4 (Table IV).
# Readings of Tables III-V: drake_pinch/backends/proto_models.py and docs/section7.md.
name: proto-sphere
description: "Section 7: the prototype hand holding the styrene-foam sphere (Table V), Fig. 20"
simulation:
  backend: prototype
  duration: 10.0
  plant: {time_step: 1.0e-3}  # s, the plant's step (SAP)
  log_period: 1.0e-3
fingers:
  masses: [0.038, 0.024, 0.054]  # kg, Table III
  lengths: [0.064, 0.064, 0.03]  # m, Table III; the tip centre at the end of link 3
  inertias: [1.0e-5, 1.0e-5, 1.0e-5]  # unused by the prototype (boxes of hand.link_widths)
  spacing: 0.08  # m between the finger bases: both objects fit (docs/section7.md)
tips:
  radius: 0.015  # m, Section 7
  hydroelastic_modulus: 2.5e5  # Pa, a soft silicone: 1.1 mm at 1 N
  resolution_hint: 0.00375  # m, R/4
  relaxation_time: 5.0e-4  # s per geometry
  friction: 1.0
object:
  shape: sphere
  radius: 0.033  # m, Table V's "0.33" read as 0.033 m
  mass: 0.0019  # kg, Table V's "0.00019" read as 0.0019 kg (styrene foam, 12.6 kg/m^3)
hand:
  # m: Drake's rigid sphere mesh at 512 triangles (5.8 mm edges) instead of 2048 at the 4 mm
  # default: half the contact polygons, 1.4x faster, Section 7 numbers within 0.08 deg
  # (docs/section7.md, Speed)
  object_resolution_hint: 0.008
controller:
  f_d: 1.0  # N, Section 7
  k_v: 0.008  # N m s/rad, Section 7
  gamma:
    kind: constant
    gamma_deg: 90.0
initial:
  # The paper's "initial non-stable position": the tips touch the object at unequal heights
  # (+-5 mm about the COM) with 0.5 N each, phi2 - phi1 10 deg away from gamma_s; from
  # t = 0 only the fingers hold the object (no support), under gravity.
  relative_orientation_deg: 100.0
  phi1_deg: -50.0
  object_position: [0.04, 0.11]  # COM in {P}, m
  contact_heights: [0.005, -0.005]
  force: 0.5
digital:
  sample_period: 1.0e-3  # s, the 1 kHz loop
  encoder_resolution_deg: 0.0167  # Table IV
  velocity_estimate: true
  velocity_cutoff_hz: 50.0
  torque_limit: 1.388  # N m at the joint: 0.257 N m (Table IV's "257", read as mN m) x 5.4
