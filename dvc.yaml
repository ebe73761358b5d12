# The experiment as a DVC pipeline. Paths follow ippal.pipeline.layout; per-iteration names come from
# `iterations` in params.yaml (composed from conf/ by `ippal compose`). tests/test_dvc_yaml.py keeps
# this file and the code in agreement.
stages:
  tile_dataset:
    cmd: python stages/tile_dataset.py
    deps:
      - stages/tile_dataset.py
      - src/ippal/pipeline/tile_dataset.py
      - src/ippal/world
      - src/ippal/uav
      - src/ippal/core
    params:
      - dataset
      - uav.camera
    outs:
      - data/world
      - data/sets
      - data/labelled/initial
      - data/pictures/tile_dataset
  pretrain:
    cmd: python stages/pretrain.py
    deps:
      - stages/pretrain.py
      - src/ippal/pipeline/pretrain.py
      - src/ippal/pipeline/common.py
      - src/ippal/learning
      - src/ippal/tracking
      - data/sets/pretrain
      - data/sets/pretrain_val
      - data/sets/val
    params:
      - model
      - pretrain
    outs:
      - data/models/model_00
