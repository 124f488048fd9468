name: can
description: full 355 ml drink can, 6.6 cm across, 12.2 cm tall, domed base and a
  2 mm rim
mesh: can.obj
units: m
mass: 0.37
mass_source: given
density: 961.1
volume: 0.000384974
center_mass:
- 0.0
- 0.0
- 0.060336
material: aluminium + liquid
friction: 0.3
extents:
- 0.066
- 0.066
- 0.122
bounds:
- - -0.033
  - -0.033
  - 0.0
- - 0.033
  - 0.033
  - 0.122
faces: 1152
hard: smooth, slippery cylinder; the 2 mm top rim is the only edge
thin_features:
- name: rim
  thickness: 0.002
  probe_origin:
  - -0.043
  - 0.0
  - 0.1205
  probe_direction:
  - 1.0
  - 0.0
  - 0.0
license: MIT
generator: simgrasp scripts/make_objects.py
