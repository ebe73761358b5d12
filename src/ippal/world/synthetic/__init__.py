"""Procedural Potsdam-like worlds: districts, materials, lighting and sensor effects.

The generator is deterministic given its seed: every random draw comes from one NumPy generator per
world, and all rasterisation goes through OpenCV drawing and vectorised NumPy.
"""
