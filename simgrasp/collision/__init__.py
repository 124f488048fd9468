"""Collision pruning: per-grasp rules against the object, table and neighbours, and gripper against gripper.

- rules: Rule, CollisionScene, CollisionResult, collision_stage, prune_collisions
- pairs: grippers_collide (every part of one gripper against every part of the other)
- sdf: boxes and capsules against the SDF and a plane
- primitives: exact box/capsule narrow-phase tests (numba)

May import: simgrasp.errors, simgrasp.config, simgrasp.objects, simgrasp.grasps, simgrasp.gripper.
"""
