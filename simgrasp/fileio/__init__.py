"""File primitives every stage uses: atomic output, YAML mappings, the shipped data, progress on stderr.

- atomic: atomic_output, check_output_file, check_output_dir
- yaml_mapping: read_yaml_mapping
- models: models_dir ($SIMGRASP_MODELS, else a wheel's simgrasp/_data/models, else the repository's
  models/), default_config_path
- progress: status lines and bars on stderr, only for a terminal (set_enabled, enabled, status, bar)

May import: simgrasp.errors.
"""
