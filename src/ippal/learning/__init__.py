"""Segmentation networks, Bayesian inference (MC dropout, ensembles), training and metrics."""
