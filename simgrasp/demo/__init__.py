"""`simgrasp demo`: the embedded default, end to end, on the shipped objects.

- run: run_demo, demo_names, object_rng
- data: demo_box, box_face_grasps (a tiny built-in object)
- kernels: compile_kernels_visibly (numba's first compilation under one status line)

May import: every stage.
"""
