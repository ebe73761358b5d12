# @package _global_
# The embedded default: a generated Potsdam-like city ("riverton") to fly over, a second riverton world
# for validation and test images (terrain the missions never see), and another city ("ashford") for
# pre-training, so that the pre-trained network meets a domain gap.
dataset:
  name: synthetic
  classes: [impervious, building, low_vegetation, tree, car, clutter]
  colours: [[255, 255, 255], [0, 0, 255], [0, 255, 255], [0, 255, 0], [255, 255, 0], [255, 0, 0]]
  ignore_index: 255
  seed: 0
  world:
    synthetic: {style: riverton, size_px: [1600, 1600], gsd_m: 0.5, seed: 0}
  holdout:
    synthetic: {style: riverton, size_px: [1600, 1600], gsd_m: 0.5, seed: 1}
  pretrain:
    synthetic: {style: ashford, size_px: [1600, 1600], gsd_m: 0.5, seed: 2}
  sets:
    pretrain: 400
    pretrain_val: 64
    val: 100
    test: 200
    test_source: holdout
    val_fraction: 0.3
    split_block_m: 100.0
    pretrain_val_fraction: 0.2
