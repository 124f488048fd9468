name: bottle
description: 'filled 0.5 l water bottle, modelled solid: 6.4 cm body, 2.7 cm neck,
  3 cm cap, 19 cm tall'
mesh: bottle.obj
units: m
mass: 0.4743
mass_source: density x volume
density: 1000.0
volume: 0.000474321
center_mass:
- 0.0
- 0.0
- 0.07583
material: PET + water
friction: 0.3
extents:
- 0.064
- 0.064
- 0.19
bounds:
- - -0.032
  - -0.032
  - 0.0
- - 0.032
  - 0.032
  - 0.19
faces: 2048
hard: slippery smooth body; the neck and cap are narrow and sit at the top, far from
  the centre of mass
thin_features:
- name: neck
  thickness: 0.027
  probe_origin:
  - 0.0
  - -0.03
  - 0.166
  probe_direction:
  - 0.0
  - 1.0
  - 0.0
license: MIT
generator: simgrasp scripts/make_objects.py
