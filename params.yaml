# GENERATED from conf/ by `ippal compose` (or `dvc exp run -S ...`). Do not edit by hand:
# change conf/ or pass overrides, then compose again.
seed: 0
num_missions: 10
iterations:
- i: 0
  mission: mission_00
  model_in: model_00
  model_out: model_01
  labelled_before: initial
  labelled_after: labelled_00
- i: 1
  mission: mission_01
  model_in: model_01
  model_out: model_02
  labelled_before: labelled_00
  labelled_after: labelled_01
- i: 2
  mission: mission_02
  model_in: model_02
  model_out: model_03
  labelled_before: labelled_01
  labelled_after: labelled_02
- i: 3
  mission: mission_03
  model_in: model_03
  model_out: model_04
  labelled_before: labelled_02
  labelled_after: labelled_03
- i: 4
  mission: mission_04
  model_in: model_04
  model_out: model_05
  labelled_before: labelled_03
  labelled_after: labelled_04
- i: 5
  mission: mission_05
  model_in: model_05
  model_out: model_06
  labelled_before: labelled_04
  labelled_after: labelled_05
- i: 6
  mission: mission_06
  model_in: model_06
  model_out: model_07
  labelled_before: labelled_05
  labelled_after: labelled_06
- i: 7
  mission: mission_07
  model_in: model_07
  model_out: model_08
  labelled_before: labelled_06
  labelled_after: labelled_07
- i: 8
  mission: mission_08
  model_in: model_08
  model_out: model_09
  labelled_before: labelled_07
  labelled_after: labelled_08
- i: 9
  mission: mission_09
  model_in: model_09
  model_out: model_10
  labelled_before: labelled_08
  labelled_after: labelled_09
mission:
  budget_s: 600.0
  start: top_left
  capture_time_s: 0.0
  max_images: 1000
mapping:
  cell_m: 1.0
  informed_prior: true
  sensor_rate_hz: 0.0
  store_dtype: float16
  logodds_dtype: float32
labelling:
  mode: oracle
  folder: labelling
  label_format: colour
  tool: png
  pseudo_labels:
    enabled: false
    min_probability: 0.9
    max_score_quantile: 0.2
    fraction: 0.05
    class_balanced: true
evaluation:
  inference: null
  ece_bins: 20
  signal_images: 64
  cost_axis: images
uav:
  camera:
    altitude_m: 16.0
    fov_deg:
    - 90.0
    - 90.0
    resolution_px:
    - 64
    - 64
    out_of_bounds: clip
  dynamics:
    max_velocity_mps: 2.0
    max_acceleration_mps2: 2.0
inference:
  method: mc_dropout
  samples: 8
  chunk_size: 64
  device: cpu
  precision: 32-true
  channels_last: false
pretrain:
  seed: 0
  enabled: true
  train:
    batch_size: 16
    max_steps: 1000
    val_every_steps: 100
    patience: 4
    min_steps: 0
    lr: 0.005
    lr_schedule: cosine
    weight_decay: null
    augment: true
    class_weighting: inverse_sqrt
    accelerator: cpu
    devices: 1
    precision: 32-true
    channels_last: false
    val_batch_size: 64
    selection: best_val
    ema_decay: null
    pseudo_label_weight: 1.0
train:
  batch_size: 8
  max_steps: 300
  val_every_steps: 50
  patience: 3
  min_steps: 0
  lr: 0.003
  lr_schedule: cosine
  weight_decay: null
  augment: true
  class_weighting: inverse_sqrt
  accelerator: cpu
  devices: 1
  precision: 32-true
  channels_last: false
  val_batch_size: 64
  selection: last
  ema_decay: 0.98
  pseudo_label_weight: 1.0
tracking:
  enabled: true
  uri: null
  experiment: ippal
  log_models: true
dataset:
  name: synthetic
  classes:
  - impervious
  - building
  - low_vegetation
  - tree
  - car
  - clutter
  colours:
  - - 255
    - 255
    - 255
  - - 0
    - 0
    - 255
  - - 0
    - 255
    - 255
  - - 0
    - 255
    - 0
  - - 255
    - 255
    - 0
  - - 255
    - 0
    - 0
  ignore_index: 255
  root: .
  encoding:
    kind: colour
    colours: null
    ignore_colours: []
    index_map: {}
    ignore_values: []
  seed: 0
  world:
    synthetic:
      style: riverton
      size_px:
      - 1600
      - 1600
      gsd_m: 0.5
      seed: 0
    raster: null
  holdout:
    synthetic:
      style: riverton
      size_px:
      - 1600
      - 1600
      gsd_m: 0.5
      seed: 1
    raster: null
    strip: null
  pretrain:
    synthetic:
      style: ashford
      size_px:
      - 1600
      - 1600
      gsd_m: 0.5
      seed: 2
    raster: null
  sets:
    pretrain: 400
    pretrain_val: 64
    val: 100
    test: 200
    test_source: holdout
    val_fraction: 0.3
    split_block_m: 100.0
    pretrain_val_fraction: 0.2
model:
  _target_: ippal.learning.unet.UNet
  name: unet
  base: 16
  dropout: 0.5
  ensemble_size: 1
acquisition:
  _target_: ippal.acquisition.uncertainty.BALD
  name: bald_mc
  unobserved_prior: 0.1
  prior_quantile: 0.9
planner:
  _target_: ippal.planning.cmaes_planner.CMAESPlanner
  name: cmaes
  horizon: 5
  lattice_fp: 0.67
  sigma_fp: 0.5
  popsize: 12
  maxiter: 45
  blocks_per_footprint: 16
annotator:
  _target_: ippal.labelling.annotators.DenseAnnotator
  name: dense
