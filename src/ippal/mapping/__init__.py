"""Probabilistic terrain maps: semantic log-odds, acquisition running means, hit and training counts."""
