# hevc_otpa scene (schema: hevc_otpa/scene.py)
#
# A lab bench: a Panda's base stands at the origin on the bench top (z = 0,
# x forward). 0.5 m in front of it sits a specimen tray with 8 cm walls holding
# two vials and a ball; an instrument (column, arm, head, tilted lens)
# overhangs the tray, leaving ~0.27 m between the tray walls and the lens.
# Metres and radians; rpy = (roll, pitch, yaw) as in URDF.
version: 1
units: m
name: lab bench
description: specimen tray under an overhanging instrument, 0.5 m in front of a Panda
# The Panda's base stands on the bench top: that contact is declared, not ignored.
allowed_contacts:
  - [panda_link0, bench_top]
boxes:
  - {name: bench_top, center: [0.40, 0.0, -0.02], size: [1.50, 1.40, 0.04]}
  - {name: tray_floor, center: [0.50, 0.0, 0.005], size: [0.30, 0.40, 0.01]}
  - {name: tray_wall_near, center: [0.355, 0.0, 0.04], size: [0.01, 0.40, 0.08]}
  - {name: tray_wall_far, center: [0.645, 0.0, 0.04], size: [0.01, 0.40, 0.08]}
  - {name: tray_wall_left, center: [0.50, 0.195, 0.04], size: [0.28, 0.01, 0.08]}
  - {name: tray_wall_right, center: [0.50, -0.195, 0.04], size: [0.28, 0.01, 0.08]}
  - {name: instrument_arm, center: [0.72, 0.0, 0.56], size: [0.40, 0.10, 0.08]}
  - {name: sample_rack, center: [0.30, -0.45, 0.06], size: [0.20, 0.10, 0.12], rpy: [0.0, 0.0, 0.4]}
spheres:
  - {name: specimen_ball, center: [0.56, 0.0, 0.04], radius: 0.03}
cylinders:
  - {name: vial_left, center: [0.45, 0.08, 0.045], radius: 0.015, height: 0.07}
  - {name: vial_right, center: [0.45, -0.08, 0.045], radius: 0.015, height: 0.07}
  - {name: instrument_column, center: [0.90, 0.0, 0.30], radius: 0.05, height: 0.60}
  - {name: instrument_head, center: [0.55, 0.0, 0.46], radius: 0.06, height: 0.12}
  - {name: instrument_lens, center: [0.54, 0.0, 0.375], radius: 0.02, height: 0.06, rpy: [0.0, 0.3, 0.0]}
  - {name: reagent_bottle, center: [0.25, 0.45, 0.10], radius: 0.04, height: 0.20}
