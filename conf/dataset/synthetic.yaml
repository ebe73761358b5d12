# @package _global_
# The embedded default: a generated Potsdam-like city ("riverton") to fly over, a second riverton world
# for validation and test images (terrain the missions never see), and another city ("ashford") for
# pre-training, so that the pre-trained network meets a domain gap.
dataset:
  name: synthetic
  classes: [impervious, building, low_vegetation, tree, car, clutter]
  colours: [[255, 255, 255], [0, 0, 255], [0, 255, 255], [0, 255, 0], [255, 255, 0], [255, 0, 0]]
  world:
    synthetic: {style: riverton, size_px: [1600, 1600]}
  holdout:
    synthetic: {style: riverton, size_px: [1600, 1600], seed: 1}
  pretrain:
    synthetic: {style: ashford, size_px: [1600, 1600], seed: 2}
  sets:
    val: 100
