import json
import os

import numpy as np
import pytest

from ippal.core.atomic import atomic_output_dir, atomic_write_text, clean_stale_temporaries
from ippal.core.errors import DataError
from ippal.core.imageset import ImageSet
from ippal.core.jsonio import dumps, read_json
from ippal.core.seeding import derive_seed


def test_atomic_dir_replaces_only_on_success(tmp_path):
    target = tmp_path / "out"
    with atomic_output_dir(target) as tmp:
        (tmp / "a.txt").write_text("first")
    assert (target / "a.txt").read_text() == "first"
    with pytest.raises(RuntimeError), atomic_output_dir(target) as tmp:
        (tmp / "a.txt").write_text("second")
        raise RuntimeError("killed")
    assert (target / "a.txt").read_text() == "first"
    assert [p.name for p in tmp_path.iterdir()] == ["out"], "temporary folder left behind"


def test_atomic_outputs_have_normal_permissions(tmp_path):
    with atomic_output_dir(tmp_path / "d") as tmp:
        atomic_write_text(tmp / "f.txt", "x")
    umask = os.umask(0)
    os.umask(umask)
    assert (tmp_path / "d").stat().st_mode & 0o777 == 0o777 & ~umask
    assert (tmp_path / "d" / "f.txt").stat().st_mode & 0o777 == 0o666 & ~umask


def test_clean_stale_temporaries(tmp_path):
    (tmp_path / ".model.tmp-123").mkdir()
    (tmp_path / "model").mkdir()
    clean_stale_temporaries(tmp_path)
    assert [p.name for p in tmp_path.iterdir()] == ["model"]


def test_json_is_deterministic_and_handles_numpy():
    a = dumps({"b": np.float32(0.5), "a": np.arange(3), "c": float("nan")})
    b = dumps({"c": float("nan"), "a": [0, 1, 2], "b": 0.5})
    assert a == b
    assert json.loads(a) == {"a": [0, 1, 2], "b": 0.5, "c": None}


def test_read_json_errors_name_the_file(tmp_path):
    with pytest.raises(DataError, match="missing.json: file not found"):
        read_json(tmp_path / "missing.json")
    bad = tmp_path / "bad.json"
    bad.write_text("{oops")
    with pytest.raises(DataError, match="bad.json: not valid JSON"):
        read_json(bad)


def test_derive_seed_is_stable_and_distinct():
    # Pinned values: the seeds must not change between processes, Python versions or releases (a
    # change would silently change every experiment), which comparing two calls in one process cannot see.
    assert derive_seed(0, "mission", 1) == 8302627454889214985
    assert derive_seed(123, "x") == 3782092860120667435
    assert derive_seed(0, "mission", 1) != derive_seed(0, "mission", 2)
    assert derive_seed(0, "mission", 1) != derive_seed(1, "mission", 1)
    assert 0 <= derive_seed(123, "x") < 2**63


def test_imageset_round_trip_and_concatenate(tmp_path):
    rng = np.random.default_rng(0)
    images = rng.integers(0, 255, (3, 8, 8, 3), dtype=np.uint8)
    labels = rng.integers(0, 6, (3, 8, 8), dtype=np.uint8)
    records = [{"pose": [i, 2 * i, 25.0]} for i in range(3)]
    s = ImageSet(images, labels, records, {"name": "x"})
    s.save(tmp_path / "set")
    loaded = ImageSet.load(tmp_path / "set", require_labels=True)
    np.testing.assert_array_equal(loaded.images, images)
    np.testing.assert_array_equal(loaded.labels, labels)
    assert loaded.records == records and loaded.meta == {"name": "x"}
    both = ImageSet.empty((8, 8)).concatenate(loaded).concatenate(loaded.subset([2]))
    assert len(both) == 4 and both.records[-1]["pose"] == [2, 4, 25.0]
    np.testing.assert_array_equal(both.poses[:, 0], [0, 1, 2, 2])


def test_imageset_load_errors(tmp_path):
    with pytest.raises(DataError, match="image set folder not found"):
        ImageSet.load(tmp_path / "nope")
    ImageSet(np.zeros((1, 4, 4, 3), np.uint8)).save(tmp_path / "unlabelled")
    with pytest.raises(DataError, match="has not been labelled"):
        ImageSet.load(tmp_path / "unlabelled", require_labels=True)
    np.save(tmp_path / "unlabelled" / "labels.npy", np.zeros((2, 4, 4), np.uint8))
    with pytest.raises(DataError, match="inconsistent image set"):
        ImageSet.load(tmp_path / "unlabelled")


def test_derive_seed_narrow_seeds_are_the_low_bits_of_the_same_hash():
    wide = derive_seed(7, "member", 1)
    assert derive_seed(7, "member", 1, bits=32) == wide & (2**32 - 1) < 2**32
    assert derive_seed(7, "member", 1, bits=32) != derive_seed(7, "member", 2, bits=32)
    with pytest.raises(ValueError, match="bits must be between 1 and 63"):
        derive_seed(7, "x", bits=64)
