"""Single-arm parallel-jaw grasps in the 17-column GraspNet-1B layout, their NMS and their pairs.

- array: Grasps (N, 17), validate_grasp_array, load_grasps
- nms: grasp_nms (same place within nms.translation and orientation within nms.rotation_deg)
- pairing: PairSet, form_pairs (all i<j pairs, d_c2c and d_w2w, chunked)

May import: simgrasp.errors, simgrasp.config, simgrasp.fileio.
"""
