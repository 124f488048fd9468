# `simgrasp demo`: the built-in run config of `simgrasp generate` (README "Generating datasets").
# The demo fills `objects` with the shipped objects (all, or --objects), and `config` with --config.
seed: 0
grasps:
  count: 100        # sampled grasps per object, after NMS (--grasps)
simulate:
  trials: 16        # MuJoCo trials per object: a seeded sample, half passing where possible (--sim)
scenes:
  count: 2          # composed cluttered scenes of shipped objects, rendered (--scenes; 0 with --objects)
  objects: 4
  views: 4
  camera: realsense
  image_scale: 0.5
executor:
  kind: local
  workers: 0        # one process per core
  retries: 1
