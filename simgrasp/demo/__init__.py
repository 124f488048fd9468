"""`simgrasp demo`: the embedded default, end to end, on the shipped objects.

- run: run_demo, demo_names, object_rng
- data: demo_box, box_face_grasps (a tiny built-in object)

May import: every stage.
"""
