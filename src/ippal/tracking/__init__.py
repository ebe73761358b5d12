"""MLflow: one experiment per study, a parent run per experiment configuration, a child run per step."""
