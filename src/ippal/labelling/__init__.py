"""Labelling collected images: the oracle (ground truth of the world) or a person (export/import)."""
