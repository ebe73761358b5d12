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
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import ClassVar

import torch

from ippal.core.errors import ConfigError
from ippal.learning.inference import InferenceConfig, Needs, Prediction, sample_count


class Acquisition(ABC):
    """A per-pixel acquisition function.

    Attributes:
        needs: what :meth:`score` reads from a :class:`Prediction` beyond the mean probabilities.
        uses_feature_database: whether :meth:`score` compares against a database of training features
            (then ``needs.features`` must hold too: collected images' features feed the database).
        database_pretrain_images: how many pre-training images join the database (0: none).
        unobserved_prior: the score assumed for map cells never observed (planners use it).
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

    def __init__(self, unobserved_prior: float | None = None) -> None:
        self.unobserved_prior = None if unobserved_prior is None else float(unobserved_prior)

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

    def reset_database(self, seed: int) -> None:  # noqa: B027 - optional hook
        """Start an empty feature database (features of an earlier model are stale); default: none kept."""

    def add_training_features(self, features: torch.Tensor) -> None:  # noqa: B027 - optional hook
        """Add encoder features (B, C, h, w) of training images to the database; default: none kept."""
