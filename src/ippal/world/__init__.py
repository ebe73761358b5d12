"""Terrain the UAV flies over: the synthetic generator, orthomosaic loaders, label encodings."""
