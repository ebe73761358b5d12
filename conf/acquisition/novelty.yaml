# @package _global_
# Representation novelty: mean cosine distance of encoder features to their k nearest training
# features (Blum et al. 2019); deterministic inference.
acquisition:
  _target_: ippal.acquisition.novelty.Novelty
  name: novelty
  k: 20
  max_vectors: 50000
  vectors_per_image: 64
  dtype: float16
  pretrain_images: 100
  chunk: 8192
  unobserved_prior: 0.7
inference:
  method: deterministic
