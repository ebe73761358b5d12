"""Pseudo labels from the terrain map: confident map cells projected back into the collected images.

After a mission its terrain map (``data/missions/mission_ii/maps``) has fused every image it took (and,
with the informed prior, every earlier one) into per-cell class log-odds and a running mean of the
acquisition score. Each pixel of a collected image is looked up in the cell under its centre
(:func:`project_map`): the normalised class posterior ``p_c = s_c / sum_k s_k`` with
``s_c = sigmoid(l_c)``, the cell's acquisition-score mean and whether the cell was observed at all.

A pixel is a pseudo-label *candidate* when its cell was observed, ``max_c p_c >= min_probability``,
its score is at most the ``max_score_quantile`` of the score over the map's observed cells (null: no
score test), and no human label covers it. From the candidates of one labelling step (the mission's
images together) ``fraction`` of their pixels are chosen (null: all candidates): with
``class_balanced`` the budget is split evenly over the classes that have candidates, a class with
fewer candidates than its share keeps all of them and its leftover goes to the others (water
filling), so that a dominant class does not swamp rare ones; within a class the pixels are drawn
uniformly. The label is ``argmax_c p_c``. Pseudo labels never count as human cost; their accuracy
against the world's ground truth is recorded, never used.

Choice of source: the map of the mission that collected the images, at the end of that mission (the
pseudo labels of an image are fixed once written, so labelling is a pure append and a later mission
never changes an earlier labelled set). The successor code rebuilds them from the latest map instead.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ippal.config.schema import check
from ippal.mapping.terrain import TerrainMap


@dataclass(frozen=True)
class PseudoLabelConfig:
    """The ``labelling.pseudo_labels`` config section."""

    enabled: bool = False
    """Add pseudo labels from the mission's terrain map to the collected images (never human cost)."""
    min_probability: float = 0.9
    """A cell's normalised class posterior must reach this for its pixels to be candidates."""
    max_score_quantile: float | None = 0.2
    """Candidates' map acquisition score must be at most this quantile of the observed cells' scores
    (the fifth the network is least uncertain about); null: no score test. Measured on the default
    world with BALD maps (benchmarks/pseudo_label_accuracy.py, docs/labelling.md), missions 0, 2 and 4
    with ``min_probability`` 0.9: q 0.2 gives 80-88 % correct pseudo labels, q 0.5 72-80 %, none 68-74 %
    on the run whose networks were trained with q 0.5; 88-96 %, 78-88 % and 74-88 % on the run with
    q 0.2, whose later networks are better."""
    fraction: float | None = 0.05
    """Pseudo-labelled pixels per image on average, as a fraction of its pixels; null: every candidate."""
    class_balanced: bool = True
    """Split the pixel budget evenly over the predicted classes (water filling), else draw uniformly."""

    def __post_init__(self) -> None:
        check(0.0 < self.min_probability <= 1.0, self, "min_probability", "a probability in (0, 1]")
        check(
            self.max_score_quantile is None or 0.0 < self.max_score_quantile <= 1.0,
            self,
            "max_score_quantile",
            "a quantile in (0, 1], or null for no score test",
        )
        check(self.fraction is None or 0.0 < self.fraction <= 1.0, self, "fraction", "a fraction in (0, 1] or null")


@dataclass(frozen=True)
class MapView:
    """The map under each pixel of N images: ``probs`` (N, K, H, W) float32 normalised class posterior,
    ``scores`` (N, H, W) float32 acquisition-score mean, ``observed`` (N, H, W) bool."""

    probs: np.ndarray
    scores: np.ndarray
    observed: np.ndarray


def pixel_cells(
    pose: np.ndarray, footprint_m: tuple[float, float], image_size: tuple[int, int], cell_m: float, grid_shape
) -> tuple[np.ndarray, np.ndarray]:
    """Row and column indices (H,) and (W,) of the map cell under each pixel centre of an image at ``pose``.

    The image spans ``footprint_m`` (width, height) centred at (x, y) with rows along +y and columns
    along +x, as the mission fuses it (:func:`ippal.mapping.terrain.resample_to_cells`).
    """
    h, w = image_size
    x0, y0 = pose[0] - footprint_m[0] / 2, pose[1] - footprint_m[1] / 2
    xs = x0 + (np.arange(w) + 0.5) * footprint_m[0] / w
    ys = y0 + (np.arange(h) + 0.5) * footprint_m[1] / h
    cols = np.clip(np.floor(xs / cell_m).astype(np.int64), 0, grid_shape[1] - 1)
    rows = np.clip(np.floor(ys / cell_m).astype(np.int64), 0, grid_shape[0] - 1)
    return rows, cols


def project_map(
    tmap: TerrainMap, layer: str, poses: np.ndarray, footprint_m: tuple[float, float], image_size: tuple[int, int]
) -> MapView:
    """The map under every pixel of images taken at ``poses`` (N, 3) metres (see :class:`MapView`)."""
    n, (h, w) = len(poses), image_size
    k = tmap.num_classes
    probs = np.zeros((n, k, h, w), np.float32)
    scores = np.zeros((n, h, w), np.float32)
    observed = np.zeros((n, h, w), bool)
    for i, pose in enumerate(poses):
        rows, cols = pixel_cells(pose, footprint_m, image_size, tmap.grid.cell_m, tmap.grid.shape)
        r0, r1, c0, c1 = int(rows.min()), int(rows.max()) + 1, int(cols.min()), int(cols.max()) + 1
        logodds = np.asarray(tmap.logodds[:, r0:r1, c0:c1], np.float32)
        s = 1.0 / (1.0 + np.exp(-logodds))
        p = s / s.sum(axis=0, keepdims=True)
        grid_rows, grid_cols = np.ix_(rows - r0, cols - c0)
        probs[i] = p[:, grid_rows, grid_cols]
        scores[i] = tmap.means[layer][rows[:, None], cols[None, :]]
        observed[i] = tmap.hits[rows[:, None], cols[None, :]] > 0
    return MapView(probs, scores, observed)


def score_threshold(tmap: TerrainMap, layer: str, quantile: float | None) -> float:
    """The ``quantile`` of the acquisition layer over the observed cells (+inf: no test or none observed)."""
    observed = tmap.hits > 0
    if quantile is None or not observed.any():
        return math.inf
    return float(np.quantile(tmap.means[layer][observed], quantile))


def candidates(view: MapView, human: np.ndarray, cfg: PseudoLabelConfig, threshold: float) -> np.ndarray:
    """(N, H, W) bool: pixels that may get a pseudo label (``human`` (N, H, W) bool: human-labelled)."""
    confident = view.probs.max(axis=1) >= cfg.min_probability
    return view.observed & confident & (view.scores <= threshold) & ~human


def balanced_quotas(available: np.ndarray, budget: int) -> np.ndarray:
    """Split ``budget`` over classes with ``available`` (K,) candidates each, as evenly as they allow.

    Water filling: classes are served from the fewest candidates up (ties: lower index first); each
    takes min(its candidates, ceil(what is left / classes left)). Returns quotas (K,) int64 summing to
    min(budget, candidates).
    """
    available = np.asarray(available, np.int64)
    quotas = np.zeros_like(available)
    left = int(min(budget, available.sum()))
    order = [int(c) for c in np.argsort(available, kind="stable") if available[c] > 0]
    for pos, c in enumerate(order):
        quotas[c] = min(int(available[c]), -(-left // (len(order) - pos)))
        left -= int(quotas[c])
    return quotas


def select(
    labels: np.ndarray,
    allowed: np.ndarray,
    budget: int | None,
    class_balanced: bool,
    rng: np.random.Generator,
    num_classes: int,
) -> np.ndarray:
    """(N, H, W) bool: the pseudo-labelled pixels chosen among ``allowed`` with map classes ``labels``."""
    flat_allowed = np.flatnonzero(allowed)
    chosen = np.zeros(allowed.size, bool)
    if budget is None or budget >= flat_allowed.size:
        chosen[flat_allowed] = True
        return chosen.reshape(allowed.shape)
    if not class_balanced:
        chosen[rng.choice(flat_allowed, size=budget, replace=False)] = True
        return chosen.reshape(allowed.shape)
    classes = labels.ravel()[flat_allowed]
    quotas = balanced_quotas(np.bincount(classes, minlength=num_classes)[:num_classes], budget)
    for c in range(num_classes):
        if quotas[c]:
            chosen[rng.choice(flat_allowed[classes == c], size=int(quotas[c]), replace=False)] = True
    return chosen.reshape(allowed.shape)


def pseudo_labels(
    view: MapView,
    human: np.ndarray,
    cfg: PseudoLabelConfig,
    threshold: float,
    ignore_index: int,
    rng: np.random.Generator,
) -> np.ndarray:
    """(N, H, W) uint8 pseudo labels (``ignore_index`` where none) for the images of ``view``."""
    allowed = candidates(view, human, cfg, threshold)
    classes = view.probs.argmax(axis=1).astype(np.uint8)
    budget = None if cfg.fraction is None else round(cfg.fraction * allowed.size)
    chosen = select(classes, allowed, budget, cfg.class_balanced, rng, view.probs.shape[1])
    return np.where(chosen, classes, np.uint8(ignore_index)).astype(np.uint8)
