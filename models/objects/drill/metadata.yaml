name: drill
description: 'cordless drill: a 5.6 cm barrel, a 3.2 cm raked grip and a battery block,
  a T shape 17.8 cm tall'
mesh: drill.obj
units: m
mass: 0.75
mass_source: given
density: 1185.7
volume: 0.000632544
center_mass:
- -0.009306
- 0.0
- 0.096557
material: plastic + metal
friction: 0.5
extents:
- 0.16
- 0.07
- 0.178
bounds:
- - -0.065
  - -0.035
  - 0.0
- - 0.095
  - 0.035
  - 0.178
faces: 388
hard: 'heavy for its size (0.75 kg) and T-shaped: the grip is the natural place, both
  grippers want it'
thin_features:
- name: grip
  thickness: 0.032
  probe_origin:
  - -0.02
  - -0.04
  - 0.08
  probe_direction:
  - 0.0
  - 1.0
  - 0.0
license: MIT
generator: simgrasp scripts/make_objects.py
