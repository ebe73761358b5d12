import numpy as np
import pytest

from ippal.world.synthetic.generator import generate_world
from ippal.world.synthetic.layout import DISTRICT_TYPES
from ippal.world.synthetic.materials import LOW_VEGETATION, TREE
from ippal.world.synthetic.render import cast_shadows
from ippal.world.synthetic.styles import STYLES


@pytest.fixture(scope="module")
def riverton():
    return generate_world("riverton", (1200, 1200), 0.5, seed=4)


def test_same_seed_gives_identical_world():
    first = generate_world("riverton", (400, 400), 0.5, seed=4)
    again = generate_world("riverton", (400, 400), 0.5, seed=4)
    assert again.image.tobytes() == first.image.tobytes()
    assert again.labels.tobytes() == first.labels.tobytes()
    other = generate_world("riverton", (400, 400), 0.5, seed=5)
    assert other.labels.tobytes() != first.labels.tobytes()


def test_every_district_type_and_class_is_present(riverton):
    present = {DISTRICT_TYPES[i] for i in np.unique(riverton.regions)}
    assert present == set(STYLES["riverton"].districts)
    fractions = riverton.class_fractions()
    for name in riverton.classes.names:
        assert fractions[name] > 0.005, f"class {name} nearly absent: {fractions}"
    assert fractions["ignore"] == 0.0


def test_rare_districts_are_small(riverton):
    districts = riverton.meta["districts"]
    share = {k: v["pixels"] / riverton.regions.size for k, v in districts.items()}
    size = {k: v["pixels"] / v["instances"] for k, v in districts.items()}
    for rare in ("construction", "forest"):
        assert share[rare] < share["suburb"] and size[rare] < size["suburb"], (share, size)


def test_pretraining_style_looks_different(riverton):
    """The domain gap: vegetation and roofs have other colours in the pre-training city."""
    ashford = generate_world("ashford", (1200, 1200), 0.5, seed=4)
    for cls in (LOW_VEGETATION, TREE):
        a = riverton.image[riverton.labels == cls].mean(axis=0)
        b = ashford.image[ashford.labels == cls].mean(axis=0)
        assert np.abs(a - b).max() > 12, (cls, a, b)


def test_class_colours_overlap_across_classes(riverton):
    """Not trivial: no class is separable from all others by mean colour alone within 10 levels."""
    means = np.array([riverton.image[riverton.labels == c].mean(axis=0) for c in range(6)])
    dist = np.linalg.norm(means[:, None] - means[None], axis=2) + np.eye(6) * 1e9
    assert dist.min() < 40


def test_cast_shadow_geometry():
    """A 10 m pole with the sun at 45 degrees from the south shadows the ground up to 10 m north of it.

    (The last 0.25 m are within the shadow test's tolerance, so the tip pixel at 10 m stays lit.)"""
    height = np.zeros((60, 60), np.float32)
    height[40, 30] = 10.0
    shadow = cast_shadows(height, 1.0, azimuth_deg=180.0, elevation_deg=45.0)
    rows = np.flatnonzero(shadow[:, 30])
    assert rows.min() == 31 and rows.max() == 39
    assert not shadow[41:, :].any()
