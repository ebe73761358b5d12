"""Planners: choose where the next training image is taken, within the budget and the world bounds."""
