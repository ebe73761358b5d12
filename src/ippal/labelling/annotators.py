"""Annotators: which pixels of a collected image a labeller is asked for (the ``annotator`` config group).

An annotator turns one image (and, for the informed ones, the network's in-flight prediction of it,
:class:`~ippal.mission.predictions.ImagePrediction`) into a :class:`Request`: the pixels to label, and
for region annotators the region each requested pixel belongs to (one click labels a whole region).
The labeller (the oracle, or a person) answers only the request (:func:`ippal.labelling.oracle.answer`);
every other pixel of the label is the ignore index. The request is the human cost: its pixels, and its
clicks (one per pixel for point annotators, one per region for superpixels; None for dense labels).

Sparse annotators share a per-image pixel budget, ``fraction`` of the image's pixels (default 0.625 %,
the successor paper's 1000 of 400 x 400) or an explicit ``pixels``:

* :class:`DenseAnnotator` - every pixel (today's labelling, the default).
* :class:`RandomPixels` - ``k`` pixels uniformly without replacement.
* :class:`UncertainPixels` - the most uncertain pixels (``score``: the prediction's entropy, or the
  mission's acquisition score). With ``pool_fraction`` > 0, ``k`` pixels are drawn uniformly from the
  top ``pool_fraction`` of the image (the successor's default 5 %: top-k alone clusters on one blob).
* :class:`ImpurityPixels` - region impurity of the predicted classes (RIPU): the entropy of the class
  histogram in a ``kernel_size`` window, high on predicted class boundaries; optionally times the
  window's mean uncertainty; pooled and drawn as above.
* :class:`Superpixels` - SLIC superpixels of the image (scikit-image) of about ``region_px`` pixels,
  most uncertain first (mean score), as many whole regions as fit the pixel budget; the labeller
  gives one class per region.

Ties in a ranking are broken by a random permutation from the request's generator, never by pixel
order (flat regions would otherwise always yield their top-left pixels).
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import ClassVar, Literal

import cv2
import numpy as np

from ippal.core.errors import ConfigError
from ippal.mission.predictions import ImagePrediction

PAPER_FRACTION = 1000 / (400 * 400)
"""Labelled pixels per image in the successor paper (Rückin et al., RA-L 2024): 1000 of 400 x 400."""


@dataclass(frozen=True)
class Request:
    """Pixels asked for in one image: ``mask`` (H, W) bool; ``regions`` (H, W) int32 region id >= 0 of
    each requested pixel and -1 elsewhere (region annotators), or None (point requests)."""

    mask: np.ndarray
    regions: np.ndarray | None = None
    dense: bool = False

    @property
    def pixels(self) -> int:
        return int(self.mask.sum())

    @property
    def clicks(self) -> int | None:
        """Labelling actions: None for dense labels, regions for region requests, else pixels."""
        if self.dense:
            return None
        if self.regions is not None:
            return int(np.unique(self.regions[self.mask]).size)
        return self.pixels


class Annotator(ABC):
    """Chooses the pixels to label in each collected image (see the module docstring).

    Attributes:
        needs_predictions: whether :meth:`request` reads the mission's prediction of the image.
    """

    needs_predictions: ClassVar[bool] = False
    name: str = "annotator"

    def __init__(self, fraction: float = PAPER_FRACTION, pixels: int | None = None) -> None:
        if not 0.0 < fraction <= 1.0:
            raise ConfigError("annotator.fraction", fraction, "a fraction of the image's pixels in (0, 1]")
        if pixels is not None and pixels < 1:
            raise ConfigError("annotator.pixels", pixels, "a number of pixels >= 1, or null to use the fraction")
        self.fraction = float(fraction)
        self.pixels = pixels

    def budget(self, shape: tuple[int, int]) -> int:
        """Pixels to request in an image of ``shape`` (H, W): ``pixels``, else round(fraction * H * W) >= 1."""
        total = shape[0] * shape[1]
        k = self.pixels if self.pixels is not None else max(1, round(self.fraction * total))
        return min(int(k), total)

    @abstractmethod
    def request(self, image: np.ndarray, prediction: ImagePrediction | None, rng: np.random.Generator) -> Request:
        """The request for ``image`` (H, W, 3) uint8, given its in-flight prediction (None if not needed)."""

    def _prediction(self, prediction: ImagePrediction | None) -> ImagePrediction:
        if prediction is None:
            raise ValueError(f"annotator '{self.name}' needs the mission's predictions of the images")
        return prediction


class DenseAnnotator(Annotator):
    """Every pixel of every image (dense labels)."""

    def __init__(self) -> None:
        super().__init__(1.0, None)

    def request(self, image: np.ndarray, prediction: ImagePrediction | None, rng: np.random.Generator) -> Request:
        return Request(np.ones(image.shape[:2], bool), None, dense=True)


class RandomPixels(Annotator):
    """``budget`` pixels drawn uniformly without replacement."""

    def request(self, image: np.ndarray, prediction: ImagePrediction | None, rng: np.random.Generator) -> Request:
        h, w = image.shape[:2]
        chosen = rng.choice(h * w, size=self.budget((h, w)), replace=False)
        return Request(_mask_of(chosen, (h, w)))


def ranked(scores: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Flat pixel indices by decreasing score; equal scores in a random order from ``rng``."""
    flat = np.asarray(scores, np.float64).ravel()
    return np.lexsort((rng.permutation(flat.size), -flat))


def pooled_top(scores: np.ndarray, k: int, pool_fraction: float, rng: np.random.Generator) -> np.ndarray:
    """Flat indices of ``k`` pixels: the top ``k`` by score (``pool_fraction`` 0), or ``k`` drawn uniformly
    from the top ``max(k, ceil(pool_fraction * pixels))``."""
    order = ranked(scores, rng)
    pool = max(k, math.ceil(pool_fraction * order.size)) if pool_fraction > 0 else k
    pool = min(pool, order.size)
    if pool == k:
        return order[:k]
    return rng.choice(order[:pool], size=k, replace=False)


def _mask_of(flat: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    mask = np.zeros(shape[0] * shape[1], bool)
    mask[flat] = True
    return mask.reshape(shape)


def _check_pool(pool_fraction: float) -> float:
    if not 0.0 <= pool_fraction <= 1.0:
        raise ConfigError("annotator.pool_fraction", pool_fraction, "a fraction in [0, 1] (0: deterministic top-k)")
    return float(pool_fraction)


ScoreSource = Literal["entropy", "acquisition"]


def uncertainty_of(prediction: ImagePrediction, source: ScoreSource) -> np.ndarray:
    """The per-pixel uncertainty (H, W) an annotator ranks by: predictive entropy or the acquisition score."""
    return prediction.entropy if source == "entropy" else prediction.scores


def _check_source(source: str) -> ScoreSource:
    if source not in ("entropy", "acquisition"):
        raise ConfigError(
            "annotator.score", source, "'entropy' (of the mean prediction) or 'acquisition' (the mission's score)"
        )
    return source  # type: ignore[return-value]


class UncertainPixels(Annotator):
    """The most uncertain pixels of the in-flight prediction (see the module docstring)."""

    needs_predictions = True

    def __init__(
        self,
        fraction: float = PAPER_FRACTION,
        pixels: int | None = None,
        score: str = "entropy",
        pool_fraction: float = 0.05,
    ) -> None:
        super().__init__(fraction, pixels)
        self.score = _check_source(score)
        self.pool_fraction = _check_pool(pool_fraction)

    def request(self, image: np.ndarray, prediction: ImagePrediction | None, rng: np.random.Generator) -> Request:
        scores = uncertainty_of(self._prediction(prediction), self.score)
        k = self.budget(scores.shape)
        return Request(_mask_of(pooled_top(scores, k, self.pool_fraction, rng), scores.shape))


def region_impurity(classes: np.ndarray, num_classes: int, kernel_size: int) -> np.ndarray:
    """Entropy (nats) of the predicted-class histogram in a ``kernel_size`` window around each pixel.

    ``classes`` (H, W) integer class indices (values >= ``num_classes`` are left out of the histograms);
    the window is clipped at the image border (counts divided by the in-image pixels of the window).
    Returns (H, W) float32, 0 inside a single-class area, up to ln(min(K, kernel_size**2)).
    """
    counts = np.stack(
        [
            cv2.boxFilter(
                (classes == c).astype(np.float32),
                -1,
                (kernel_size, kernel_size),
                normalize=False,
                borderType=cv2.BORDER_CONSTANT,
            )
            for c in range(num_classes)
        ]
    )
    total = counts.sum(axis=0)
    p = counts / np.maximum(total, 1.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        terms = np.where(p > 0, p * np.log(np.where(p > 0, p, 1.0)), 0.0)
    return (-terms.sum(axis=0)).astype(np.float32)


class ImpurityPixels(Annotator):
    """Pixels on predicted class boundaries: region impurity (RIPU), see the module docstring."""

    needs_predictions = True

    def __init__(
        self,
        fraction: float = PAPER_FRACTION,
        pixels: int | None = None,
        kernel_size: int = 3,
        with_uncertainty: bool = False,
        score: str = "entropy",
        pool_fraction: float = 0.05,
    ) -> None:
        super().__init__(fraction, pixels)
        if kernel_size < 3 or kernel_size % 2 == 0:
            raise ConfigError("annotator.kernel_size", kernel_size, "an odd window size >= 3 (pixels)")
        self.kernel_size = int(kernel_size)
        self.with_uncertainty = bool(with_uncertainty)
        self.score = _check_source(score)
        self.pool_fraction = _check_pool(pool_fraction)

    def scores(self, prediction: ImagePrediction) -> np.ndarray:
        """(H, W) impurity, times the window's mean uncertainty with ``with_uncertainty``."""
        impurity = region_impurity(prediction.classes, prediction.num_classes, self.kernel_size)
        if not self.with_uncertainty:
            return impurity
        window = (self.kernel_size, self.kernel_size)
        mean = cv2.blur(uncertainty_of(prediction, self.score).astype(np.float32), window)
        return impurity * mean

    def request(self, image: np.ndarray, prediction: ImagePrediction | None, rng: np.random.Generator) -> Request:
        scores = self.scores(self._prediction(prediction))
        k = self.budget(scores.shape)
        return Request(_mask_of(pooled_top(scores, k, self.pool_fraction, rng), scores.shape))


class Superpixels(Annotator):
    """Whole SLIC superpixels, most uncertain first, within the pixel budget (one click per region)."""

    needs_predictions = True

    def __init__(
        self,
        fraction: float = PAPER_FRACTION,
        pixels: int | None = None,
        region_px: int = 16,
        compactness: float = 10.0,
        score: str = "entropy",
    ) -> None:
        super().__init__(fraction, pixels)
        if region_px < 1:
            raise ConfigError("annotator.region_px", region_px, "a mean superpixel size >= 1 pixel")
        if compactness <= 0:
            raise ConfigError("annotator.compactness", compactness, "a SLIC compactness > 0")
        self.region_px = int(region_px)
        self.compactness = float(compactness)
        self.score = _check_source(score)

    def segments(self, image: np.ndarray) -> np.ndarray:
        """(H, W) int32 superpixel ids 0..R-1 of ``image`` (H, W, 3) uint8 (SLIC, deterministic)."""
        from skimage.segmentation import slic

        h, w = image.shape[:2]
        labels = slic(
            image,
            n_segments=max(1, round(h * w / self.region_px)),
            compactness=self.compactness,
            start_label=0,
            channel_axis=-1,
        )
        _, dense_ids = np.unique(labels, return_inverse=True)
        return dense_ids.reshape(h, w).astype(np.int32)

    def request(self, image: np.ndarray, prediction: ImagePrediction | None, rng: np.random.Generator) -> Request:
        uncertainty = uncertainty_of(self._prediction(prediction), self.score)
        regions = self.segments(image)
        count = int(regions.max()) + 1
        sizes = np.bincount(regions.ravel(), minlength=count)
        means = np.bincount(regions.ravel(), uncertainty.ravel().astype(np.float64), count) / np.maximum(sizes, 1)
        budget = self.budget(regions.shape)
        order = ranked(means, rng)
        chosen, used = [], 0
        for r in order:
            if used + sizes[r] <= budget:
                chosen.append(r)
                used += int(sizes[r])
            if used == budget:
                break
        if not chosen:  # every region is larger than the budget: the most uncertain one (cost recorded)
            chosen = [int(order[0])]
        mask = np.isin(regions, chosen)
        return Request(mask, np.where(mask, regions, -1).astype(np.int32))
