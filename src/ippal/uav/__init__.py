"""The simulated UAV: a downward camera, image capture at a pose, flight time between poses."""
