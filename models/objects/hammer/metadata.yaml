name: hammer
description: 'claw hammer: a 19.2 cm oval handle (2.25 x 3 cm) and an 11 cm head with
  a 12 mm claw'
mesh: hammer.obj
units: m
mass: 0.4
mass_source: given
density: 2805.7
volume: 0.000142566
center_mass:
- 0.120416
- 0.001195
- 0.0135
material: steel head, wooden handle (uniform density assumed)
friction: 0.4
extents:
- 0.1935
- 0.11
- 0.027
bounds:
- - 0.0
  - -0.045
  - 0.0
- - 0.1935
  - 0.065
  - 0.027
faces: 318
hard: long and thin; the head is offset from the handle, the claw is 12 mm thick;
  uniform density puts the centre of mass nearer the handle than on a real hammer
thin_features:
- name: claw
  thickness: 0.012
  probe_origin:
  - 0.18
  - 0.05
  - 0.03
  probe_direction:
  - 0.0
  - 0.0
  - -1.0
license: MIT
generator: simgrasp scripts/make_objects.py
