name: bowl
description: ceramic bowl, 15 cm across, 6.6 cm tall, 3.5 mm wall, foot ring
mesh: bowl.obj
units: m
mass: 0.2647
mass_source: density x volume
density: 2300.0
volume: 0.000115082
center_mass:
- 0.0
- 0.0
- 0.032233
material: ceramic
friction: 0.35
extents:
- 0.15
- 0.15
- 0.066
bounds:
- - -0.075
  - -0.075
  - 0.0
- - 0.075
  - 0.075
  - 0.066
faces: 3456
hard: '15 cm across, wider than the gripper: only the 3.5 mm wall (at the rim) and
  the 6.8 cm foot ring can be taken, so both grippers crowd the rim'
thin_features:
- name: wall at the rim
  thickness: 0.0035
  probe_origin:
  - -0.085
  - 0.0
  - 0.065
  probe_direction:
  - 1.0
  - 0.0
  - 0.0
- name: bottom
  thickness: 0.0035
  probe_origin:
  - 0.0
  - 0.0
  - 0.056
  probe_direction:
  - 0.0
  - 0.0
  - -1.0
license: MIT
generator: simgrasp scripts/make_objects.py
