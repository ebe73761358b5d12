"""Tiled log-odds: same values as a dense array, memory only where written, dense reads and files."""

import numpy as np
import pytest

from ippal.mapping.grid import CellRect
from ippal.mapping.tiles import TiledLayers


def random_rects(rng, shape, n, max_side):
    h, w = shape
    for _ in range(n):
        rw, rh = (int(v) for v in rng.integers(1, max_side + 1, 2))
        x0, y0 = int(rng.integers(0, w - rw + 1)), int(rng.integers(0, h - rh + 1))
        yield CellRect(x0, y0, x0 + rw, y0 + rh)


@pytest.mark.parametrize("dtype", [np.float32, np.float16])
def test_additions_equal_a_dense_array_bit_for_bit(dtype):
    """Sums of any rectangles (straddling tiles and the ragged right/bottom edge) equal dense NumPy."""
    rng = np.random.default_rng(0)
    shape, fill = (37, 53), -1.5
    tiled = TiledLayers(3, shape, fill, dtype, tile=8)
    dense = np.full((3, *shape), fill, dtype)
    for rect in random_rects(rng, shape, 60, 20):
        values = rng.normal(0, 4, (3, rect.height, rect.width)).astype(np.float32)
        tiled.add(rect, values)
        view = dense[:, rect.y0 : rect.y1, rect.x0 : rect.x1]
        np.add(view, values, out=view, casting="same_kind")
    np.testing.assert_array_equal(tiled.to_array(), dense)
    np.testing.assert_array_equal(np.asarray(tiled), dense)
    np.testing.assert_array_equal(tiled.argmax(), np.argmax(dense, axis=0))


def test_memory_follows_the_tiles_written():
    tiled = TiledLayers(7, (1000, 900), 0.0, np.float32, tile=100)
    assert tiled.nbytes == 0 and tiled.tiles_allocated == 0
    tiled.add(CellRect(150, 120, 250, 330), np.ones((7, 210, 100), np.float32))  # tiles x 1-2, y 1-3
    assert tiled.tiles_allocated == 6
    assert tiled.nbytes == 6 * 7 * 100 * 100 * 4
    tiled.add(CellRect(850, 950, 900, 1000), np.ones((7, 50, 50), np.float32))  # the corner tile
    assert tiled.tiles_allocated == 7 and tiled.nbytes == 7 * 7 * 100 * 100 * 4
    before = tiled.nbytes
    assert tiled[3, 500, 500] == 0.0 and tiled[:, 600:700, 10:20].shape == (7, 100, 10)
    tiled.to_array()
    tiled.argmax()
    assert tiled.nbytes == before, "reading never allocates"
    half = TiledLayers(7, (1000, 900), 0.0, np.float16, tile=100)
    half.add(CellRect(150, 120, 250, 330), np.ones((7, 210, 100), np.float32))
    assert half.nbytes == 6 * 7 * 100 * 100 * 2


@pytest.mark.parametrize(
    "key",
    [
        (0, 0, 0),
        (2, -1, -1),
        (1,),
        (slice(None), 5),
        (slice(None), slice(3, 20), slice(7, 30)),
        (slice(0, 3, 2), slice(None, None, 3), slice(40, 10, -2)),
        (-1, slice(30, 30), slice(None)),
        (slice(None), 17, slice(5, None)),
    ],
)
def test_indexing_is_numpy_basic_indexing(key):
    rng = np.random.default_rng(1)
    tiled = TiledLayers(3, (37, 53), 0.25, np.float32, tile=8)
    for rect in random_rects(rng, (37, 53), 10, 15):
        tiled.add(rect, rng.normal(size=(3, rect.height, rect.width)).astype(np.float32))
    dense = tiled.to_array()
    np.testing.assert_array_equal(tiled[key], dense[key])
    assert tiled[key].shape == dense[key].shape


def test_bad_additions_name_shape_and_grid():
    tiled = TiledLayers(2, (10, 10), 0.0)
    with pytest.raises(ValueError, match=r"expected \(2, 3, 4\)"):
        tiled.add(CellRect(0, 0, 4, 3), np.zeros((2, 4, 3), np.float32))
    with pytest.raises(ValueError, match="outside the 10 x 10 grid"):
        tiled.add(CellRect(8, 8, 12, 10), np.zeros((2, 2, 4), np.float32))
    with pytest.raises(TypeError, match="integers and slices"):
        tiled[0, [1, 2]]


@pytest.mark.parametrize("stored", ["float16", "float32"])
def test_npy_file_is_what_np_save_writes_and_loads_back_sparse(tmp_path, stored):
    rng = np.random.default_rng(2)
    tiled = TiledLayers(4, (45, 70), -1.0986123, np.float32, tile=16)
    for rect in random_rects(rng, (45, 20), 5, 12):  # only the left part of the grid
        tiled.add(rect, rng.normal(size=(4, rect.height, rect.width)).astype(np.float32))
    tiled.save_npy(tmp_path / "tiled.npy", stored)
    np.save(tmp_path / "dense.npy", tiled.to_array().astype(stored))
    assert (tmp_path / "tiled.npy").read_bytes() == (tmp_path / "dense.npy").read_bytes()
    fill = np.float32(np.float32(-1.0986123).astype(stored))
    back = TiledLayers.from_array(np.load(tmp_path / "tiled.npy", mmap_mode="r"), fill, np.float32, tile=16)
    np.testing.assert_array_equal(back.to_array(), np.load(tmp_path / "dense.npy").astype(np.float32))
    assert 0 < back.tiles_allocated <= 3 * 2, "tiles that hold only the fill stay unallocated"
