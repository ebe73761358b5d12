"""Acquisition functions: per-pixel information scores of an image from a prediction."""
