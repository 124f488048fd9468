"""`simgrasp generate`: whole datasets from one run config, resumable, on a local pool or Ray.

- spec: RunSpec, load_run (the run config, checked before any work)
- shards: ShardSpec, plan_shards, run_shard (one object, or one object of a frame or composed scene)
- seeds: shard_seed, scene_seed (from the run seed and the shard's id only)
- compose, cameras, render, export, scenes: composed cluttered scenes, their images and GraspNet-1B export
- manifest: Manifest (RUN/manifest.json, written by the driver only)
- executors: LocalExecutor (process pool), RayExecutor (Ray tasks), with retries
- run: generate, summary_lines

May import: every stage.
"""
