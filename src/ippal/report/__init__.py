"""Pictures for people: worlds with legends, maps, flown paths, active-learning curves."""
