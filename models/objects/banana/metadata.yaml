name: banana
description: 'banana: a curved, ridged tube 17.6 cm along its arc, 3.6 cm thick, with
  a 9 mm stalk'
mesh: banana.obj
units: m
mass: 0.12
mass_source: given
density: 1074.0
volume: 0.000111729
center_mass:
- 0.004723
- 0.006001
- 0.017983
material: fruit
friction: 0.4
extents:
- 0.163744
- 0.054902
- 0.035966
bounds:
- - -0.082242
  - -0.018506
  - 0.0
- - 0.081501
  - 0.036396
  - 0.035966
faces: 1920
hard: 'curved and tapering: the normals turn along the body, and the stalk is only
  9-10 mm thick'
thin_features:
- name: stalk
  thickness: 0.009798
  probe_origin:
  - -0.070685
  - 0.025717
  - 0.05
  probe_direction:
  - 0.0
  - 0.0
  - -1.0
- name: body
  thickness: 0.035285
  probe_origin:
  - 0.001872
  - 1.6e-05
  - 0.06
  probe_direction:
  - 0.0
  - 0.0
  - -1.0
license: MIT
generator: simgrasp scripts/make_objects.py
