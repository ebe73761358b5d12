import math

import numpy as np
import pytest
import torch

from ippal.acquisition.novelty import FeatureDatabase, Novelty
from ippal.acquisition.uncertainty import BALD, PredictiveEntropy, bald_from_prediction
from ippal.learning.inference import Prediction, entropy


def prediction(samples: torch.Tensor, features=None) -> Prediction:
    """From explicit per-sample probabilities (T, B, K, H, W)."""
    return Prediction(samples.mean(0), entropy(samples, dim=2).mean(0), features, samples.shape[0])


def test_bald_is_zero_when_samples_agree_and_positive_when_they_disagree():
    p = torch.tensor([0.7, 0.2, 0.1]).view(1, 1, 3, 1, 1).repeat(5, 1, 1, 1, 1)
    assert bald_from_prediction(prediction(p)).item() == pytest.approx(0.0, abs=1e-6)
    disagree = torch.zeros(2, 1, 2, 1, 1)
    disagree[0, 0, 0], disagree[1, 0, 1] = 1.0, 1.0  # two confident samples, opposite classes
    assert bald_from_prediction(prediction(disagree)).item() == pytest.approx(math.log(2), abs=1e-5)


def _entropy(p):
    return -sum(x * math.log(x) for x in p if x > 0)


def test_bald_of_two_samples_is_the_jensen_gap():
    """T = 2: BALD = H((p + q) / 2) - (H(p) + H(q)) / 2, computed by hand in double precision."""
    p, q = [0.7, 0.2, 0.1], [0.1, 0.3, 0.6]
    samples = torch.tensor([p, q], dtype=torch.float64).view(2, 1, 3, 1, 1)
    expected = _entropy([(a + b) / 2 for a, b in zip(p, q, strict=True)]) - (_entropy(p) + _entropy(q)) / 2
    assert expected > 0.1
    assert BALD().score(prediction(samples)).item() == pytest.approx(expected, abs=1e-6)
    same = torch.tensor([p, p], dtype=torch.float64).view(2, 1, 3, 1, 1)
    assert BALD().score(prediction(same)).item() == pytest.approx(0.0, abs=1e-7)


def test_bald_matches_the_definition_on_random_samples():
    """Per pixel, H[mean_t p_t] - mean_t H[p_t] from NumPy over 8 random samples of 6 classes."""
    samples = torch.distributions.Dirichlet(torch.ones(6)).sample((8, 2, 5, 5)).permute(0, 1, 4, 2, 3)
    s = samples.double().numpy()
    mean = s.mean(0)
    expected = -(mean * np.log(mean)).sum(1) - (-(s * np.log(s)).sum(2)).mean(0)
    np.testing.assert_allclose(BALD().score(prediction(samples)).numpy(), expected, atol=1e-5)
    assert expected.min() > 0.01, "random samples disagree everywhere"


def test_bald_refuses_a_deterministic_prediction():
    p = torch.full((1, 1, 2, 1, 1), 0.5)
    with pytest.raises(ValueError, match="T >= 2"):
        BALD().score(prediction(p))


def test_entropy_is_bounded_by_log_k():
    samples = torch.distributions.Dirichlet(torch.ones(6)).sample((1, 3, 4, 4)).permute(0, 1, 4, 2, 3)
    scores = PredictiveEntropy().score(prediction(samples))
    assert (scores <= math.log(6) + 1e-6).all()
    uniform = torch.full((1, 1, 6, 1, 1), 1 / 6)
    assert PredictiveEntropy().score(prediction(uniform)).item() == pytest.approx(math.log(6), rel=1e-5)
    assert PredictiveEntropy().prior_for(6) == pytest.approx(math.log(6))


def test_novelty_is_zero_for_a_feature_in_the_database():
    feats = torch.randn(1, 16, 2, 3)
    acq = Novelty(k=1, dtype="float32", vectors_per_image=None)
    acq.add_training_features(feats)
    probs = torch.full((1, 4, 16, 24), 0.25)
    scores = acq.score(Prediction(probs, entropy(probs), feats, 1))
    assert scores.shape == (1, 16, 24)
    assert scores.abs().max().item() < 1e-5
    other = torch.randn(1, 16, 2, 3)
    assert acq.score(Prediction(probs, entropy(probs), other, 1)).mean().item() > 0.05


def test_novelty_matches_brute_force_and_is_chunk_independent():
    gen = torch.Generator().manual_seed(0)
    db = FeatureDatabase(max_vectors=10_000, dtype="float32")
    db.add(torch.randn(4, 8, 5, 5, generator=gen))
    queries = torch.randn(30, 8, generator=gen)
    k = 7
    expected = (1 - (torch.nn.functional.normalize(queries, dim=1) @ db.vectors.T).abs()).topk(k, largest=False).values
    expected = expected.mean(1)
    torch.testing.assert_close(db.knn_distance(queries, k, chunk=1000), expected, rtol=1e-5, atol=1e-6)
    torch.testing.assert_close(db.knn_distance(queries, k, chunk=9), expected, rtol=1e-5, atol=1e-6)


def test_feature_database_memory_is_bounded():
    db = FeatureDatabase(max_vectors=50, vectors_per_image=8, dtype="float16")
    for _ in range(20):
        db.add(torch.randn(2, 4, 4, 4))
    assert len(db) == 50 and db.vectors.dtype == torch.float16
    empty = Novelty()
    probs = torch.full((1, 2, 8, 8), 0.5)
    assert (empty.score(Prediction(probs, entropy(probs), torch.randn(1, 4, 1, 1), 1)) == 1).all()
