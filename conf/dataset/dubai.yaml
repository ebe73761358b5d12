# @package _global_
# Real satellite imagery of Dubai (MBRSC / Humans in the Loop, CC0), from ../shared/realdata or
# $IPPAL_REALDATA: tile 8 (a 3x3 mosaic) is the world, its right quarter the validation/test terrain,
# tiles 1-6 the pre-training images. The GSD is not published; 0.25 m/px is a nominal value.
dataset:
  name: dubai
  root: ${oc.env:IPPAL_REALDATA,../shared/realdata}/dubai-mbrsc-hitl
  classes: [building, land, road, vegetation, water]
  colours: [[60, 16, 152], [132, 41, 246], [110, 193, 228], [254, 221, 58], [226, 169, 41]]
  encoding:
    ignore_colours: [[155, 155, 155], [0, 0, 0]]   # "unlabeled" and stray black pixels
  world:
    raster:
      image: tile8/images/image_part_*.jpg
      labels: tile8/masks/image_part_*.png
      grid: [3, 3]
      gsd_m: 0.25
      scale: 0.5
  holdout:
    strip: {}       # the right quarter (StripHoldout's defaults)
  pretrain:
    raster:
      image: pretrain/tile*/images/image_part_*.jpg
      labels: pretrain/tile*/masks/image_part_*.png
      gsd_m: 0.25
      scale: 0.5
  sets:
    val: 100
