"""The HDF5 dataset file, as simgrasp.fileio.schema describes it (docs/dataset.md), written atomically.

- dataset: write_dataset
- run: open_run (a generate run's shards and pairs as numpy arrays)

May import: every stage up to simgrasp.pipeline.
"""
