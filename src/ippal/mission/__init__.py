"""One mission: fly under the budget, see, map, plan; the informed prior; the flight log."""
