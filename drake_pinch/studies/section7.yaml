# Section 7: for which starts is the desired relative orientation "roughly achieved"? The
# prototype hand (backend prototype, full digital loop, gravity on) from starts swept over the
# contact heights (zipped: h1 = -h2, the presets' +-5 mm among them) and the initial relative
# orientation phi2(0) - phi1(0) = gamma_s + delta, delta from -40 to +40 deg (zipped with
# phi1(0) = -(phi2(0) - phi1(0))/2, the presets' symmetric split; delta = +10 deg with
# +-5 mm is reproduce --section 7's cube-45 / sphere-45 start), at gamma_s = 45 deg, on the
# cube and the sphere of Table V. 7 x 9 x 2 = 126 runs of 4 s: from the presets' start the
# grasp meets its relations by 1.1-1.5 s, and the final orientation error and eq. (27)
# residual at 4 s are those at 10 s within 0.02 deg (docs/section7.md, Where "roughly
# achieved" holds). The object is the last axis, so that a sweep cut short holds both objects
# at the same starts.
name: section7
study: section7
description: "Section 7 hand: contact heights x initial relative orientation, cube and sphere"
base: proto-cube
set:
  controller.gamma.gamma_deg: 45.0
  simulation.duration: 4.0
axes:
  # the heights out of order, so that a sweep cut short still spans them
  - zip:
      - {path: "initial.contact_heights[0]",
         values: [-0.015, 0.005, 0.015, -0.005, 0.01, 0.0, -0.01]}
      - {path: "initial.contact_heights[1]",
         values: [0.015, -0.005, -0.015, 0.005, -0.01, 0.0, 0.01]}
  - zip:
      - {path: initial.relative_orientation_deg, linspace: {start: 5.0, stop: 85.0, num: 9}}
      - {path: initial.phi1_deg, linspace: {start: -2.5, stop: -42.5, num: 9}}
  - zip:
      - {path: object.shape, values: [cube, sphere]}
      - {path: object.mass, values: [0.0021, 0.0019]}
      - {path: object.radius, values: [0.02, 0.033]}
      - {path: hand.object_resolution_hint, values: [0.004, 0.008]}
