"""GraspNet-1Billion input: scene frames on disk as grasp arrays, poses and table gravity.

- reader: read_frame (graspnetAPI's loadGrasp, fric_coef_thresh 0.4), in_object_frame
- input: graspnet_input (one object of a frame, with its table and neighbours)
- labels: approach views, template rotations, rigid transforms
- fixture: write_fixture (a tiny valid GraspNet-1B tree)

May import: everything up to simgrasp.collision.
"""
