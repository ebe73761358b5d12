"""The control acquisition functions: random scores on BALD's scale without location, a constant score."""

import numpy as np
import pytest
import torch

from ippal.acquisition.base import Acquisition
from ippal.acquisition.controls import RandomScore, UniformScore
from ippal.acquisition.novelty import Novelty
from ippal.acquisition.uncertainty import BALD, PredictiveEntropy, bald_from_prediction
from ippal.core.errors import ConfigError
from ippal.learning.inference import Prediction, entropy

SIZE = 64


def prediction(disagreement: torch.Tensor, batch: int = 2) -> Prediction:
    """Two MC samples per pixel over 2 classes whose BALD grows with ``disagreement`` (H, W) in [0, 0.5)."""
    a = 0.5 + disagreement
    first = torch.stack([a, 1 - a])  # (2, H, W)
    second = torch.stack([1 - a, a])
    samples = torch.stack([first, second])[:, None].repeat(1, batch, 1, 1, 1)  # (T=2, B, K=2, H, W)
    return Prediction(samples.mean(0), entropy(samples, dim=2).mean(0), None, 2)


def structured(level: float = 0.45) -> torch.Tensor:
    """High disagreement in the left half, none in the right half."""
    d = torch.zeros(SIZE, SIZE)
    d[:, : SIZE // 2] = level
    return d


def test_random_first_batch_has_its_own_bald_mean_and_no_spatial_information():
    pred = prediction(structured())
    bald = bald_from_prediction(pred)
    scores = RandomScore().score(pred)
    assert scores.shape == bald.shape and scores.dtype == torch.float32 and (scores >= 0).all()
    m = bald.double().mean().item()
    assert m > 0.1
    assert scores.double().mean().item() == pytest.approx(m, rel=0.05)
    # Where BALD is high and where it is 0 the scores have the same distribution: no correlation.
    corr = np.corrcoef(scores.flatten().numpy(), bald.flatten().numpy())[0, 1]
    assert abs(corr) < 0.05
    left, right = scores[..., : SIZE // 2], scores[..., SIZE // 2 :]
    assert left.mean().item() == pytest.approx(right.mean().item(), rel=0.08)
    # Neighbouring pixels are independent (an exponential draw per pixel, not a smooth field).
    neighbours = np.corrcoef(scores[..., :-1].flatten().numpy(), scores[..., 1:].flatten().numpy())[0, 1]
    assert abs(neighbours) < 0.05
    # Exponential: standard deviation equal to the mean.
    assert scores.double().std().item() == pytest.approx(m, rel=0.08)


def test_random_scores_depend_on_the_bald_map_only_through_its_mean():
    """Two BALD maps with the same mean but different layouts give identical scores under one seed."""
    left = structured()
    right = torch.flip(left, dims=[1])
    a, b = RandomScore(), RandomScore()
    a.start_mission(5)
    b.start_mission(5)
    pa, pb = prediction(left), prediction(right)
    assert not torch.equal(bald_from_prediction(pa), bald_from_prediction(pb))
    torch.testing.assert_close(a.score(pa), b.score(pb), rtol=1e-6, atol=0.0)


def test_random_scale_is_the_running_bald_mean_of_earlier_batches():
    acq = RandomScore()
    acq.start_mission(1)
    first, second, third = prediction(structured(0.45)), prediction(structured(0.1)), prediction(structured(0.3))
    m1 = bald_from_prediction(first).double().mean().item()
    m2 = bald_from_prediction(second).double().mean().item()
    assert m1 > 4 * m2  # the second batch's own mean would be far off
    acq.score(first)
    assert acq.running_mean == pytest.approx(m1)
    s2 = acq.score(second)
    assert s2.double().mean().item() == pytest.approx(m1, rel=0.05)  # scale from before this batch
    s3 = acq.score(third)
    assert s3.double().mean().item() == pytest.approx((m1 + m2) / 2, rel=0.05)  # equal pixel counts
    # A new mission forgets the earlier BALD scores: the first batch uses its own mean again.
    acq.start_mission(1)
    assert acq.running_mean is None
    assert acq.score(second).double().mean().item() == pytest.approx(m2, rel=0.05)


def test_random_scores_are_fixed_by_the_mission_seed():
    pred = prediction(structured())

    def mission(seed: int) -> list[torch.Tensor]:
        acq = RandomScore()
        acq.start_mission(seed)
        return [acq.score(pred) for _ in range(3)]

    same, again, other = mission(3), mission(3), mission(4)
    for x, y in zip(same, again, strict=True):
        assert torch.equal(x, y)
    for x, y in zip(same, other, strict=True):
        assert not torch.allclose(x, y)
    assert not torch.allclose(same[0], same[1])  # a fresh draw per batch, not a repeated pattern
    # The torch global RNG (MC-dropout masks) neither drives nor is driven by the control's generator.
    torch.manual_seed(0)
    acq = RandomScore()
    acq.start_mission(3)
    first = acq.score(pred)
    torch.rand(10)
    assert torch.equal(first, same[0]) and torch.equal(acq.score(pred), same[1])


def test_random_needs_bald_inference():
    assert RandomScore.needs == BALD.needs and RandomScore.needs.min_samples == 2
    single = Prediction(torch.full((1, 2, 4, 4), 0.5), None, None, 1)
    with pytest.raises(ValueError, match="T >= 2"):
        RandomScore().score(single)


def test_uniform_is_constant_whatever_the_prediction():
    acq = UniformScore()
    assert acq.value == 0.01 and not UniformScore.needs.mean_entropy and UniformScore.needs.min_samples == 1
    for disagreement in (structured(), torch.zeros(SIZE, SIZE)):
        scores = acq.score(prediction(disagreement, batch=3))
        assert scores.shape == (3, SIZE, SIZE) and scores.dtype == torch.float32
        assert torch.equal(scores, torch.full_like(scores, 0.01))
    assert torch.equal(UniformScore(value=0.25).score(prediction(structured())), torch.full((2, SIZE, SIZE), 0.25))
    for bad in (-0.1, float("inf"), float("nan"), True):
        with pytest.raises(ConfigError, match="acquisition.value"):
            UniformScore(value=bad)


@pytest.mark.parametrize("cls", [BALD, PredictiveEntropy, Novelty, RandomScore, UniformScore])
def test_prior_quantile_defaults_to_0_9_and_is_checked(cls: type[Acquisition]):
    assert cls().prior_quantile == 0.9
    assert cls(prior_quantile=None).prior_quantile is None
    assert cls(prior_quantile=1).prior_quantile == 1.0
    for bad in (0.0, -0.5, 1.5, True, "high"):
        with pytest.raises(ConfigError, match=r"acquisition.prior_quantile.*\(0, 1\]"):
            cls(prior_quantile=bad)
