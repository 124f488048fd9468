"""The gripper definition (models/grippers/<name>/gripper.yaml), its MJCF model, and where its parts are for a grasp.

- geometry: GripperGeometry, load_gripper, gripper_for
- mjcf: gripper_mjcf, write_gripper_mjcf (python -m simgrasp.gripper.mjcf)
- placement: gripper_parts, closing_regions, object_T_base, finger_joint_positions (object frame)

May import: simgrasp.errors, simgrasp.config, simgrasp.fileio, simgrasp.grasps.
"""
