# @package _global_
# ISPRS Potsdam as in the paper: point dataset.root (or $IPPAL_POTSDAM) at your download of the
# benchmark (https://www.isprs.org/education/benchmarks/UrbanSemLab/); see docs/datasets.md.
# World: the 3x3 tiles 2_10 .. 4_12 stitched (6000 px each at 5 cm, resampled by 1/3 to 15 cm, a
# 900 m x 900 m world as in the paper); validation/test: tiles 5_10 .. 5_12 (terrain not flown over);
# pre-training: the synthetic "ashford" city (same class set).
dataset:
  name: potsdam
  root: ${oc.env:IPPAL_POTSDAM,data/external/potsdam}
  classes: [impervious, building, low_vegetation, tree, car, clutter]
  colours: [[255, 255, 255], [0, 0, 255], [0, 255, 255], [0, 255, 0], [255, 255, 0], [255, 0, 0]]
  encoding:                 # 5_Labels_all: ISPRS colour coding, the colours above
    ignore_colours: [[0, 0, 0]]
  world:
    raster:
      image: [2_Ortho_RGB/top_potsdam_2_10_RGB.tif, 2_Ortho_RGB/top_potsdam_2_11_RGB.tif,
              2_Ortho_RGB/top_potsdam_2_12_RGB.tif, 2_Ortho_RGB/top_potsdam_3_10_RGB.tif,
              2_Ortho_RGB/top_potsdam_3_11_RGB.tif, 2_Ortho_RGB/top_potsdam_3_12_RGB.tif,
              2_Ortho_RGB/top_potsdam_4_10_RGB.tif, 2_Ortho_RGB/top_potsdam_4_11_RGB.tif,
              2_Ortho_RGB/top_potsdam_4_12_RGB.tif]
      labels: [5_Labels_all/top_potsdam_2_10_label.tif, 5_Labels_all/top_potsdam_2_11_label.tif,
               5_Labels_all/top_potsdam_2_12_label.tif, 5_Labels_all/top_potsdam_3_10_label.tif,
               5_Labels_all/top_potsdam_3_11_label.tif, 5_Labels_all/top_potsdam_3_12_label.tif,
               5_Labels_all/top_potsdam_4_10_label.tif, 5_Labels_all/top_potsdam_4_11_label.tif,
               5_Labels_all/top_potsdam_4_12_label.tif]
      grid: [3, 3]
      gsd_m: 0.05
      scale: 0.333333333333
  holdout:
    raster:
      image: [2_Ortho_RGB/top_potsdam_5_10_RGB.tif, 2_Ortho_RGB/top_potsdam_5_11_RGB.tif,
              2_Ortho_RGB/top_potsdam_5_12_RGB.tif]
      labels: [5_Labels_all/top_potsdam_5_10_label.tif, 5_Labels_all/top_potsdam_5_11_label.tif,
               5_Labels_all/top_potsdam_5_12_label.tif]
      grid: [1, 3]
      gsd_m: 0.05
      scale: 0.333333333333
  pretrain:
    synthetic: {style: ashford, size_px: [2000, 2000], gsd_m: 0.15, seed: 2}
  sets:
    pretrain: 1000
    pretrain_val: 100
    val: 200
    test: 1000
uav:
  camera:
    altitude_m: 30.0
    resolution_px: [400, 400]
