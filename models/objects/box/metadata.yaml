name: box
description: cracker box, 5 x 9 x 15 cm
mesh: box.obj
units: m
mass: 0.3
mass_source: given
density: 444.4
volume: 0.000675
center_mass:
- 0.0
- 0.0
- 0.075
material: cardboard + food
friction: 0.4
extents:
- 0.05
- 0.09
- 0.15
bounds:
- - -0.025
  - -0.045
  - 0.0
- - 0.025
  - 0.045
  - 0.15
faces: 12
hard: flat faces and sharp edges; the 15 cm side does not fit the 10 cm gripper
thin_features: []
license: MIT
generator: simgrasp scripts/make_objects.py
