# hevc_otpa scene (schema: hevc_otpa/scene.py)
#
# A table (top at z = 0) with an open two-shelf cabinet to the front left of
# the robot base (at the origin), a tilted box and a lying bottle on the
# shelves, and a ball on the table. Metres and radians.
version: 1
units: m
name: shelf
boxes:
  - {name: table_top, center: [0.35, 0.0, -0.02], size: [1.30, 1.60, 0.04]}
  - {name: shelf_left_side, center: [0.60, 0.69, 0.35], size: [0.30, 0.02, 0.70]}
  - {name: shelf_right_side, center: [0.60, 0.21, 0.35], size: [0.30, 0.02, 0.70]}
  - {name: shelf_back, center: [0.74, 0.45, 0.35], size: [0.02, 0.46, 0.70]}
  - {name: shelf_board_low, center: [0.60, 0.45, 0.01], size: [0.30, 0.46, 0.02]}
  - {name: shelf_board_mid, center: [0.60, 0.45, 0.35], size: [0.30, 0.46, 0.02]}
  - {name: shelf_board_top, center: [0.60, 0.45, 0.69], size: [0.30, 0.46, 0.02]}
  - {name: tilted_box, center: [0.58, 0.40, 0.43], size: [0.12, 0.08, 0.14], rpy: [0.0, 0.0, 0.6]}
spheres:
  - {name: ball, center: [0.45, -0.30, 0.05], radius: 0.05}
cylinders:
  - {name: lying_bottle, center: [0.58, 0.50, 0.065], radius: 0.035, height: 0.22, rpy: [1.5707963267948966, 0.0, 0.0]}
  - {name: mug, center: [0.30, -0.45, 0.05], radius: 0.04, height: 0.10}
