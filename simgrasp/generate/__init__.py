"""`simgrasp generate`: whole datasets from one run config, resumable, on a local pool or Ray.

- spec: RunSpec, load_run (the run config, checked before any work)
- shards: ShardSpec, plan_shards, run_shard, shard_seed (one object, or one object of a frame)
- manifest: Manifest (RUN/manifest.json, written by the driver only)
- executors: LocalExecutor (process pool), RayExecutor (Ray tasks), with retries
- run: generate, summary_lines

May import: every stage.
"""
