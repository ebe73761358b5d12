import cv2
import numpy as np
import pytest

from ippal.core.errors import DataError
from ippal.world.imageio import read_rgb, stitch_grid


def test_reads_png_jpeg_tiff_as_rgb(tmp_path):
    rgb = np.zeros((6, 5, 3), np.uint8)
    rgb[..., 0] = 200  # red
    for suffix in (".png", ".tif"):
        cv2.imwrite(str(tmp_path / f"a{suffix}"), rgb[:, :, ::-1])
        np.testing.assert_array_equal(read_rgb(tmp_path / f"a{suffix}"), rgb)
    cv2.imwrite(str(tmp_path / "a.jpg"), rgb[:, :, ::-1])
    assert read_rgb(tmp_path / "a.jpg")[0, 0, 0] > 180


def test_sixteen_bit_needs_value_range(tmp_path):
    raw = np.full((4, 4, 3), 4000, np.uint16)
    cv2.imwrite(str(tmp_path / "b.tif"), raw)
    with pytest.raises(DataError, match="b.tif: raster has dtype uint16; set the dataset's value_range"):
        read_rgb(tmp_path / "b.tif")
    assert read_rgb(tmp_path / "b.tif", value_range=(0, 8000))[0, 0, 0] == 128


def test_missing_and_unreadable_files(tmp_path):
    with pytest.raises(DataError, match="nope.png: file not found"):
        read_rgb(tmp_path / "nope.png")
    (tmp_path / "broken.png").write_bytes(b"not a png")
    with pytest.raises(DataError, match="broken.png: unreadable raster"):
        read_rgb(tmp_path / "broken.png")
    (tmp_path / "x.bmp").write_bytes(b"")
    with pytest.raises(DataError, match="unsupported raster format"):
        read_rgb(tmp_path / "x.bmp")


def test_stitch_grid_and_mismatch_errors():
    a, b = np.zeros((4, 3, 3), np.uint8), np.ones((4, 2, 3), np.uint8)
    c, d = np.full((2, 4, 3), 2, np.uint8), np.full((2, 1, 3), 3, np.uint8)
    out = stitch_grid([[a, b], [c, d]], [["a", "b"], ["c", "d"]])
    assert out.shape == (6, 5, 3) and out[0, 3, 0] == 1 and out[5, 4, 0] == 3
    with pytest.raises(DataError, match="a: parts of grid row 0 do not stitch: heights differ"):
        stitch_grid([[a, c]], [["a", "c"]])
    with pytest.raises(DataError, match="grid rows do not stitch: total widths differ"):
        stitch_grid([[a], [c]], [["a"], ["c"]])
