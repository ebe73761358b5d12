"""The acquisition interface: ``score(prediction) -> (B, H, W)`` per-pixel scores, higher = more useful.

An acquisition function declares what it reads from inference (:attr:`Acquisition.needs`): the mean
class probabilities always, optionally per-sample statistics (the mean entropy over T samples, with
the fewest T it is defined for) and encoder features. Perception asks ``predict`` for exactly that, and
:meth:`Acquisition.check_inference` reports a configuration that cannot provide it (BALD with a single
deterministic pass) before a mission flies.

Functions that compare images with the training data keep a feature database
(:attr:`Acquisition.uses_feature_database`): the mission stage rebuilds it with the current model
(:meth:`reset_database`, then :meth:`add_training_features` for the labelled images and
:attr:`database_pretrain_images` pre-training images) and the mission loop adds every collected image.

Before a mission scores its first image (the informed map prior included) the mission stage calls
:meth:`start_mission` with the mission's seed: functions with per-mission state (the ``random``
control's generator and running mean) start it there.

Planners assume a score for map cells never observed. With :attr:`prior_quantile` set (the default,
0.9) it is that quantile of the acquisition layer over the observed cells, recomputed at every
decision (``ippal.mapping.prior``), so that it lies on the scale the network actually outputs;
``unobserved_prior`` (or :meth:`prior_for`'s default) is used only while no cell is observed, or
always with ``prior_quantile: null``.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import ClassVar

import torch

from ippal.core.errors import ConfigError
from ippal.learning.inference import InferenceConfig, Needs, Prediction, sample_count

DEFAULT_PRIOR_QUANTILE = 0.9
"""Default :attr:`Acquisition.prior_quantile`: unobserved cells count as the 90th percentile of the
observed ones, optimistic enough to draw the planner into new ground, on the network's own scale (a
fixed 0.1 is about 100x the mapped BALD of the default network, so planners only spread out)."""


class Acquisition(ABC):
    """A per-pixel acquisition function.

    Attributes:
        needs: what :meth:`score` reads from a :class:`Prediction` beyond the mean probabilities.
        uses_feature_database: whether :meth:`score` compares against a database of training features
            (then ``needs.features`` must hold too: collected images' features feed the database).
        database_pretrain_images: how many pre-training images join the database (0: none).
        unobserved_prior: the fixed score assumed for map cells never observed (None: the function's
            default, :meth:`prior_for`); with ``prior_quantile`` set, only while no cell is observed.
        prior_quantile: None, or the quantile q in (0, 1] of the acquisition layer over the observed
            cells that planners assume for unobserved cells (recomputed at every decision).
    """

    needs: ClassVar[Needs] = Needs()
    uses_feature_database: ClassVar[bool] = False
    default_prior: ClassVar[float] = 0.1
    layer: ClassVar[str] = "uncertainty"
    """Name of the terrain-map layer its scores are fused into."""
    database_pretrain_images: int = 0

    def __init_subclass__(cls, **kwargs) -> None:
        super().__init_subclass__(**kwargs)
        if cls.uses_feature_database and not cls.needs.features:
            raise TypeError(f"{cls.__name__}: uses_feature_database needs needs.features (collected images feed it)")

    def __init__(
        self, unobserved_prior: float | None = None, prior_quantile: float | None = DEFAULT_PRIOR_QUANTILE
    ) -> None:
        self.unobserved_prior = None if unobserved_prior is None else float(unobserved_prior)
        self.prior_quantile = check_prior_quantile(prior_quantile)

    def prior_for(self, num_classes: int) -> float:
        """The configured unobserved-cell score, or this function's default for ``num_classes``."""
        return self.default_prior if self.unobserved_prior is None else self.unobserved_prior

    def check_inference(self, inference: InferenceConfig, members: int) -> None:
        """Raise a :class:`ConfigError` if ``inference`` over ``members`` networks cannot give :attr:`needs`.

        Call it before any image is scored (Perception does), so that a mismatch stops a stage at once.
        """
        need = self.needs.min_samples
        have = sample_count(inference, members)
        if have >= need:
            return
        what = f"{type(self).__name__} (acquisition._target_ {type(self).__module__}.{type(self).__name__})"
        if inference.method == "ensemble":
            raise ConfigError(
                "model.ensemble_size",
                members,
                f"at least {need} ensemble members for acquisition {what}, which needs T >= {need} samples per "
                f"image; inference.method 'ensemble' gives T = {have}",
            )
        raise ConfigError(
            "inference.method",
            inference.method,
            f"an inference method giving T >= {need} samples per image for acquisition {what}: 'mc_dropout' "
            f"(inference.samples >= {need}) or 'ensemble' (model.ensemble_size >= {need}); "
            f"'{inference.method}' gives T = {have}",
        )

    @abstractmethod
    def score(self, prediction: Prediction) -> torch.Tensor:
        """(B, H, W) float scores at the prediction's image resolution."""

    def start_mission(self, seed: int) -> None:  # noqa: B027 - optional hook
        """Start a mission's per-mission state from ``seed`` (derived from the experiment seed and the
        mission index); called before the mission scores its first image. Default: no state."""

    def reset_database(self, seed: int) -> None:  # noqa: B027 - optional hook
        """Start an empty feature database (features of an earlier model are stale); default: none kept."""

    def add_training_features(self, features: torch.Tensor) -> None:  # noqa: B027 - optional hook
        """Add encoder features (B, C, h, w) of training images to the database; default: none kept."""


def check_prior_quantile(value: float | None) -> float | None:
    """``value`` as a float in (0, 1], or None; anything else is a :class:`ConfigError` naming the key."""
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0.0 < float(value) <= 1.0:
        raise ConfigError(
            "acquisition.prior_quantile",
            value,
            "a quantile in (0, 1] of the observed cells' scores, or null for the fixed acquisition.unobserved_prior",
        )
    return float(value)
