"""Shared basics: error types, atomic output, deterministic seeds and JSON, image sets."""
