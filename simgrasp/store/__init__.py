"""The HDF5 dataset file: the schema README documents, written atomically.

- dataset: write_dataset

May import: every stage up to simgrasp.pipeline.
"""
