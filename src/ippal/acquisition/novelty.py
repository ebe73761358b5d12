"""Representation novelty (Blum et al. 2019; the paper's eq. 6).

Per encoder-feature pixel r: the mean over its k nearest training features d of ``1 - |cos(r, d)|``,
upsampled to the image. The database holds the encoder features of the training images (with the
current model: it is rebuilt after every re-training) and grows with every image collected for
training during a mission. Memory is bounded: unit vectors in float16 (or float32), at most
``vectors_per_image`` per image and ``max_vectors`` in all (a seeded random subset beyond that);
the k-NN search runs over database chunks, keeping a running top-k.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F

from ippal.acquisition.base import DEFAULT_PRIOR_QUANTILE, Acquisition
from ippal.learning.inference import Needs, Prediction


class FeatureDatabase:
    """Unit-norm feature vectors ``(N, C)``; k-nearest-neighbour cosine distances against them."""

    def __init__(
        self, max_vectors: int = 50_000, vectors_per_image: int | None = None, dtype: str = "float16", seed: int = 0
    ) -> None:
        self.max_vectors = int(max_vectors)
        self.vectors_per_image = vectors_per_image
        self.dtype = {"float16": torch.float16, "float32": torch.float32}[dtype]
        self.gen = torch.Generator().manual_seed(int(seed))
        self.vectors: torch.Tensor | None = None

    def __len__(self) -> int:
        return 0 if self.vectors is None else int(self.vectors.shape[0])

    def add(self, features: torch.Tensor) -> None:
        """Add the feature pixels of ``features`` (B, C, h, w)."""
        b, c = features.shape[:2]
        vecs = F.normalize(features.float().permute(0, 2, 3, 1).reshape(b, -1, c), dim=-1)
        if self.vectors_per_image is not None and vecs.shape[1] > self.vectors_per_image:
            idx = torch.stack(
                [torch.randperm(vecs.shape[1], generator=self.gen)[: self.vectors_per_image] for _ in range(b)]
            )
            vecs = torch.gather(vecs, 1, idx[..., None].expand(-1, -1, c))
        vecs = vecs.reshape(-1, c).to(self.dtype)
        self.vectors = vecs if self.vectors is None else torch.cat([self.vectors, vecs])
        if len(self) > self.max_vectors:
            keep = torch.randperm(len(self), generator=self.gen)[: self.max_vectors].sort().values
            self.vectors = self.vectors[keep]

    @torch.inference_mode()
    def knn_distance(self, queries: torch.Tensor, k: int, chunk: int = 8192) -> torch.Tensor:
        """Mean of ``1 - |cos|`` to the ``k`` nearest database vectors, for unit queries (M, C)."""
        assert self.vectors is not None
        k = min(k, len(self))
        q = F.normalize(queries.float(), dim=-1)
        best = torch.full((q.shape[0], 0), -1.0)
        for start in range(0, len(self), chunk):
            sims = (q @ self.vectors[start : start + chunk].float().T).abs()
            best = torch.topk(torch.cat([best, sims], dim=1), k, dim=1).values
        return (1.0 - best.clamp(max=1.0)).mean(dim=1)


class Novelty(Acquisition):
    """Per-pixel representation novelty against a database of training features."""

    needs = Needs(features=True)
    uses_feature_database = True
    default_prior = 0.7
    layer = "novelty"

    def __init__(
        self,
        k: int = 20,
        max_vectors: int = 50_000,
        vectors_per_image: int | None = 64,
        dtype: str = "float16",
        pretrain_images: int = 100,
        chunk: int = 8192,
        unobserved_prior: float | None = None,
        seed: int = 0,
        prior_quantile: float | None = DEFAULT_PRIOR_QUANTILE,
    ) -> None:
        super().__init__(unobserved_prior, prior_quantile)
        if k < 1:
            raise ValueError(f"k must be >= 1, got {k}")
        self.k = int(k)
        self.chunk = int(chunk)
        if pretrain_images < 0:
            raise ValueError(f"pretrain_images must be >= 0, got {pretrain_images}")
        self.database_pretrain_images = int(pretrain_images)
        """How many pre-training images join the database (the network was trained on them too)."""
        self.db = FeatureDatabase(max_vectors, vectors_per_image, dtype, seed)

    def score(self, prediction: Prediction) -> torch.Tensor:
        feats = prediction.features
        if feats is None:
            raise ValueError("novelty needs encoder features (predict(..., needs=Novelty.needs))")
        b, c, h, w = feats.shape
        size = prediction.probs.shape[-2:]
        if len(self.db) == 0:
            return torch.ones(b, *size)
        dist = self.db.knn_distance(feats.permute(0, 2, 3, 1).reshape(-1, c), self.k, self.chunk).reshape(b, 1, h, w)
        return F.interpolate(dist, size=size, mode="nearest")[:, 0]

    def add_training_features(self, features: torch.Tensor) -> None:
        self.db.add(features)

    def reset_database(self, seed: int) -> None:
        """Start a new, empty database seeded with ``seed`` (after re-training old features are stale)."""
        self.db = FeatureDatabase(
            self.db.max_vectors,
            self.db.vectors_per_image,
            "float16" if self.db.dtype == torch.float16 else "float32",
            int(seed),
        )
