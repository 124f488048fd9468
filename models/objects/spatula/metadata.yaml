name: spatula
description: 'nylon turner: a 11.5 cm oval handle and a 7 x 6 cm blade only 2.5 mm
  thick'
mesh: spatula.obj
units: m
mass: 0.0442
mass_source: density x volume
density: 1150.0
volume: 3.8437e-05
center_mass:
- 0.088965
- 0.0
- 0.0066
material: nylon
friction: 0.35
extents:
- 0.19
- 0.07
- 0.0132
bounds:
- - 0.0
  - -0.035
  - 0.0
- - 0.19
  - 0.035
  - 0.0132
faces: 142
hard: 'the blade is 2.5 mm thick: jaws must pinch it flat, and the SDF resolves it
  with barely a node'
thin_features:
- name: blade
  thickness: 0.0025
  probe_origin:
  - 0.16
  - 0.0
  - 0.0366
  probe_direction:
  - 0.0
  - 0.0
  - -1.0
license: MIT
generator: simgrasp scripts/make_objects.py
