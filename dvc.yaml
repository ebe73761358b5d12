# The experiment as a DVC pipeline. Paths follow ippal.pipeline.layout; per-iteration names come from
# `iterations` in params.yaml (composed from conf/ by `ippal compose`, generated from num_missions).
# tests/test_dvc_yaml.py keeps this file and the code in agreement. The code deps (stages/, src/) are
# each stage's import closure: `python -m ippal.pipeline.stage_deps --write` regenerates them.
stages:
  tile_dataset:
    cmd: python stages/tile_dataset.py
    deps:
      - stages/tile_dataset.py
      - src/ippal/__init__.py
      - src/ippal/config/__init__.py
      - src/ippal/config/iterations.py
      - src/ippal/config/params.py
      - src/ippal/config/resolvers.py
      - src/ippal/config/root.py
      - src/ippal/config/schema.py
      - src/ippal/config/structured.py
      - src/ippal/core/__init__.py
      - src/ippal/core/atomic.py
      - src/ippal/core/errors.py
      - src/ippal/core/imageset.py
      - src/ippal/core/jsonio.py
      - src/ippal/core/logs.py
      - src/ippal/core/rect.py
      - src/ippal/core/seeding.py
      - src/ippal/pipeline/__init__.py
      - src/ippal/pipeline/cli.py
      - src/ippal/pipeline/guard.py
      - src/ippal/pipeline/layout.py
      - src/ippal/pipeline/tile_dataset.py
      - src/ippal/report/__init__.py
      - src/ippal/report/pictures.py
      - src/ippal/uav/__init__.py
      - src/ippal/uav/camera.py
      - src/ippal/uav/sampling.py
      - src/ippal/uav/survey.py
      - src/ippal/world
    params:
      - dataset
      - uav.camera
    outs:
      - data/world
      - data/sets
      - data/labelled/initial
    plots:
      - data/pictures/tile_dataset

  pretrain:
    cmd: python stages/pretrain.py
    deps:
      - stages/pretrain.py
      - src/ippal/__init__.py
      - src/ippal/config/__init__.py
      - src/ippal/config/iterations.py
      - src/ippal/config/params.py
      - src/ippal/config/resolvers.py
      - src/ippal/config/root.py
      - src/ippal/config/schema.py
      - src/ippal/config/structured.py
      - src/ippal/config/targets.py
      - src/ippal/core/__init__.py
      - src/ippal/core/atomic.py
      - src/ippal/core/errors.py
      - src/ippal/core/imageset.py
      - src/ippal/core/jsonio.py
      - src/ippal/core/logs.py
      - src/ippal/core/progress.py
      - src/ippal/core/seeding.py
      - src/ippal/learning
      - src/ippal/pipeline/__init__.py
      - src/ippal/pipeline/cli.py
      - src/ippal/pipeline/common.py
      - src/ippal/pipeline/guard.py
      - src/ippal/pipeline/layout.py
      - src/ippal/pipeline/pretrain.py
      - src/ippal/tracking
      - src/ippal/world/__init__.py
      - src/ippal/world/classes.py
      - data/sets/pretrain
      - data/sets/pretrain_val
      - data/sets/val
    params:
      - model
      - pretrain
    outs:
      - data/models/model_00

  mission:
    foreach: ${iterations}
    do:
      cmd: python stages/mission.py --iteration ${item.i}
      deps:
        - stages/mission.py
        - src/ippal/__init__.py
        - src/ippal/acquisition
        - src/ippal/config/__init__.py
        - src/ippal/config/iterations.py
        - src/ippal/config/params.py
        - src/ippal/config/resolvers.py
        - src/ippal/config/root.py
        - src/ippal/config/schema.py
        - src/ippal/config/structured.py
        - src/ippal/config/targets.py
        - src/ippal/core
        - src/ippal/learning/__init__.py
        - src/ippal/learning/config.py
        - src/ippal/learning/erfnet.py
        - src/ippal/learning/inference.py
        - src/ippal/learning/metrics.py
        - src/ippal/learning/models.py
        - src/ippal/learning/precision.py
        - src/ippal/learning/unet.py
        - src/ippal/mapping
        - src/ippal/mission
        - src/ippal/pipeline/__init__.py
        - src/ippal/pipeline/cli.py
        - src/ippal/pipeline/common.py
        - src/ippal/pipeline/evaluation_config.py
        - src/ippal/pipeline/guard.py
        - src/ippal/pipeline/layout.py
        - src/ippal/pipeline/mission.py
        - src/ippal/planning
        - src/ippal/report/__init__.py
        - src/ippal/report/maps.py
        - src/ippal/report/pictures.py
        - src/ippal/tracking
        - src/ippal/uav/__init__.py
        - src/ippal/uav/camera.py
        - src/ippal/uav/flight.py
        - src/ippal/world/__init__.py
        - src/ippal/world/classes.py
        - src/ippal/world/resample.py
        - src/ippal/world/world.py
        - data/world
        - data/sets/pretrain
        - data/sets/test
        - data/models/${item.model_in}
        - data/labelled/${item.labelled_before}
      params:
        - seed
        - uav
        - mission
        - mapping
        - planner
        - acquisition
        - inference
        - model
        - evaluation.signal_images
        - evaluation.ece_bins
      outs:
        - data/missions/${item.mission}
      plots:
        - data/pictures/${item.mission}

  label:
    foreach: ${iterations}
    do:
      cmd: python stages/label.py --iteration ${item.i}
      deps:
        - stages/label.py
        - src/ippal/__init__.py
        - src/ippal/config/__init__.py
        - src/ippal/config/iterations.py
        - src/ippal/config/params.py
        - src/ippal/config/resolvers.py
        - src/ippal/config/root.py
        - src/ippal/config/schema.py
        - src/ippal/config/structured.py
        - src/ippal/config/targets.py
        - src/ippal/core/__init__.py
        - src/ippal/core/atomic.py
        - src/ippal/core/errors.py
        - src/ippal/core/imageset.py
        - src/ippal/core/jsonio.py
        - src/ippal/core/logs.py
        - src/ippal/core/rect.py
        - src/ippal/core/seeding.py
        - src/ippal/labelling/__init__.py
        - src/ippal/labelling/annotators.py
        - src/ippal/labelling/brush_rle.py
        - src/ippal/labelling/config.py
        - src/ippal/labelling/human.py
        - src/ippal/labelling/labelstudio.py
        - src/ippal/labelling/oracle.py
        - src/ippal/labelling/pseudo.py
        - src/ippal/mapping/__init__.py
        - src/ippal/mapping/grid.py
        - src/ippal/mapping/terrain.py
        - src/ippal/mapping/tiles.py
        - src/ippal/mission/__init__.py
        - src/ippal/mission/predictions.py
        - src/ippal/pipeline/__init__.py
        - src/ippal/pipeline/cli.py
        - src/ippal/pipeline/guard.py
        - src/ippal/pipeline/label.py
        - src/ippal/pipeline/layout.py
        - src/ippal/tracking
        - src/ippal/uav/__init__.py
        - src/ippal/uav/camera.py
        - src/ippal/world/__init__.py
        - src/ippal/world/classes.py
        - src/ippal/world/encoding.py
        - src/ippal/world/imageio.py
        - src/ippal/world/resample.py
        - src/ippal/world/world.py
        - data/world
        - data/missions/${item.mission}
        - data/labelled/${item.labelled_before}
      params:
        - seed
        - labelling
        - annotator
        - uav.camera
      outs:
        - data/labelled/${item.labelled_after}

  retrain:
    foreach: ${iterations}
    do:
      cmd: python stages/retrain.py --iteration ${item.i}
      deps:
        - stages/retrain.py
        - src/ippal/__init__.py
        - src/ippal/config/__init__.py
        - src/ippal/config/iterations.py
        - src/ippal/config/params.py
        - src/ippal/config/resolvers.py
        - src/ippal/config/root.py
        - src/ippal/config/schema.py
        - src/ippal/config/structured.py
        - src/ippal/config/targets.py
        - src/ippal/core/__init__.py
        - src/ippal/core/atomic.py
        - src/ippal/core/errors.py
        - src/ippal/core/imageset.py
        - src/ippal/core/jsonio.py
        - src/ippal/core/logs.py
        - src/ippal/core/progress.py
        - src/ippal/core/seeding.py
        - src/ippal/learning
        - src/ippal/pipeline/__init__.py
        - src/ippal/pipeline/cli.py
        - src/ippal/pipeline/common.py
        - src/ippal/pipeline/guard.py
        - src/ippal/pipeline/label_cost.py
        - src/ippal/pipeline/layout.py
        - src/ippal/pipeline/retrain.py
        - src/ippal/tracking
        - data/models/model_00
        - data/labelled/${item.labelled_after}
        - data/sets/val
      params:
        - seed
        - model
        - train
      outs:
        - data/models/${item.model_out}

  evaluate:
    cmd: python stages/evaluate.py
    deps:
      - stages/evaluate.py
      - src/ippal/__init__.py
      - src/ippal/config/__init__.py
      - src/ippal/config/iterations.py
      - src/ippal/config/params.py
      - src/ippal/config/resolvers.py
      - src/ippal/config/root.py
      - src/ippal/config/schema.py
      - src/ippal/config/structured.py
      - src/ippal/config/targets.py
      - src/ippal/core/__init__.py
      - src/ippal/core/atomic.py
      - src/ippal/core/errors.py
      - src/ippal/core/imageset.py
      - src/ippal/core/jsonio.py
      - src/ippal/core/logs.py
      - src/ippal/core/seeding.py
      - src/ippal/learning/__init__.py
      - src/ippal/learning/config.py
      - src/ippal/learning/erfnet.py
      - src/ippal/learning/inference.py
      - src/ippal/learning/metrics.py
      - src/ippal/learning/models.py
      - src/ippal/learning/precision.py
      - src/ippal/learning/unet.py
      - src/ippal/pipeline/__init__.py
      - src/ippal/pipeline/cli.py
      - src/ippal/pipeline/common.py
      - src/ippal/pipeline/evaluate.py
      - src/ippal/pipeline/evaluation_config.py
      - src/ippal/pipeline/guard.py
      - src/ippal/pipeline/label_cost.py
      - src/ippal/pipeline/layout.py
      - src/ippal/report/__init__.py
      - src/ippal/report/curves.py
      - src/ippal/tracking
      - data/models
      - data/missions
      - data/sets/test
    params:
      - seed
      - num_missions
      - model
      - inference
      - evaluation
      - tracking
    metrics:
      - metrics/summary.json:
          cache: false
      - metrics/evaluation.json:
          cache: false
    outs:
      - plots/active_learning.csv:
          cache: false
      - plots/per_class_iou.csv:
          cache: false
      - plots/active_learning.png:
          cache: false
      - plots/per_class_iou.png:
          cache: false
      # "The results reached this working copy's MLflow": git-ignored and uncached, so absent in a
      # fresh clone, where evaluate then runs and logs the parent run's test metrics. persist keeps
      # evaluate out of DVC's run-cache, which would restore the file without logging anything.
      - data/tracking/evaluate.json:
          cache: false
          persist: true

# What `dvc plots show` draws: images only, so that the page renders offline (DVC's CSV plots
# load Vega from a CDN). The CSVs stay outputs for your own tools.
plots:
  - plots/active_learning.png
  - plots/per_class_iou.png
