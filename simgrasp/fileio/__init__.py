"""File primitives every stage uses: atomic output, YAML mappings, the models folder.

- atomic: atomic_output, check_output_file, check_output_dir
- yaml_mapping: read_yaml_mapping
- models: models_dir ($SIMGRASP_MODELS, else the repository's models/)

May import: simgrasp.errors.
"""
