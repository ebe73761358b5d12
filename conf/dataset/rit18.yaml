# @package _global_
# RIT-18 (Kemker et al. 2018) as in the paper: point dataset.root (or $IPPAL_RIT18) at a folder with
# the RGB orthomosaic and the annotation as a grey index image (see docs/datasets.md for how to export
# them from the .mat release). The 19 raw classes are merged into 5 (plus ignore) as in the paper;
# validation and test images come from the flight world itself (the dataset has one orthomosaic).
dataset:
  name: rit18
  root: ${oc.env:IPPAL_RIT18,data/external/rit18}
  classes: [road, vegetation, building, rocks_sand, water]
  colours: [[128, 128, 128], [0, 160, 0], [200, 0, 0], [210, 180, 140], [0, 90, 200]]
  encoding:
    kind: index
    # raw id -> class: 1 road marking, 4 vehicle, 18 asphalt -> road; 2 tree, 13 other vegetation,
    # 14 grass -> vegetation; 3 building; 12 rocks, 15 sand -> rocks_sand; 16 lake, 17 pond -> water.
    index_map: {1: 0, 4: 0, 18: 0, 2: 1, 13: 1, 14: 1, 3: 2, 12: 3, 15: 3, 16: 4, 17: 4}
    ignore_values: [0, 5, 6, 7, 8, 9, 10, 11, 255]
  world:
    raster:
      image: rgb_ortho.png
      labels: anno_ortho.png
      gsd_m: 0.08
  pretrain:
    synthetic: {style: ashford, size_px: [1600, 1600], seed: 2}
  sets:
    val: 200
    test: 1000
    test_source: flight_world
uav:
  camera:
    altitude_m: 15.0
    resolution_px: [400, 400]
