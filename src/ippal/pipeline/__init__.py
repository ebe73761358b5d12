"""The experiment's steps as plain functions of (params, project root): tile_dataset, pretrain,
mission, label, retrain, evaluate. The DVC stages and the sweep runner both call these."""
