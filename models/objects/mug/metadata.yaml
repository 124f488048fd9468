name: mug
description: ceramic mug, 8 cm across, 9.5 cm tall, 3.5 mm wall, a 9 mm D-ring handle
mesh: mug.obj
units: m
mass: 0.2534
mass_source: density x volume
density: 2300.0
volume: 0.000110171
center_mass:
- 0.003168
- 0.0
- 0.037715
material: ceramic
friction: 0.35
extents:
- 0.1165
- 0.08
- 0.095
bounds:
- - -0.04
  - -0.04
  - 0.0
- - 0.0765
  - 0.04
  - 0.095
faces: 1646
hard: the 9 mm handle and the 3.5 mm wall are the natural pinches, and two grippers
  on them come within centimetres of each other; hollow, open at the top
thin_features:
- name: handle
  thickness: 0.009
  probe_origin:
  - 0.0965
  - 0.0
  - 0.05
  probe_direction:
  - -1.0
  - 0.0
  - 0.0
- name: wall
  thickness: 0.0035
  probe_origin:
  - -0.06
  - 0.0
  - 0.06
  probe_direction:
  - 1.0
  - 0.0
  - 0.0
- name: bottom
  thickness: 0.006
  probe_origin:
  - 0.0
  - 0.0
  - 0.085
  probe_direction:
  - 0.0
  - 0.0
  - -1.0
license: MIT
generator: simgrasp scripts/make_objects.py
