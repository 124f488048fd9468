"""File primitives every stage uses: atomic output, YAML mappings, the shipped data, progress on stderr.

- atomic: atomic_output, check_output_file, check_output_dir
- yaml_mapping: read_yaml_mapping
- models: models_dir ($SIMGRASP_MODELS, else a wheel's simgrasp/_data/models, else the repository's
  models/), default_config_path
- progress: status lines and bars on stderr, only for a terminal (set_enabled, enabled, status, bar)
- numba_cache, jit: numba's kernel cache folder, named by the sources (ensure_numba_cache), and the
  `njit` every kernel is defined with, which chooses it first (cache_note)
- mujoco_gl: MuJoCo's offscreen OpenGL, chosen before mujoco is imported (choose_mujoco_gl)
- schema: the dataset file's schema, every HDF5 path with its dtype, shape, unit, frame, doc and codes
  (Node entries, Outcome, OUTCOME_TABLE, parse_code_table); `python -m simgrasp.fileio.schema --markdown`
  writes docs/dataset.md

May import: simgrasp.errors.
"""
