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


@pytest.mark.parametrize("suffix", [".jpg", ".png"])
def test_file_cut_to_a_third_is_refused(tmp_path, suffix):
    """Issue 10, 7e: OpenCV decodes a truncated JPEG with a warning and grey rows; we refuse it."""
    rgb = np.random.default_rng(0).integers(0, 255, (120, 160, 3), dtype=np.uint8)
    whole = tmp_path / f"whole{suffix}"
    cv2.imwrite(str(whole), rgb[:, :, ::-1])
    data = whole.read_bytes()
    cut = tmp_path / f"cut{suffix}"
    cut.write_bytes(data[: len(data) // 3])
    kind = "JPEG" if suffix == ".jpg" else "PNG"
    with pytest.raises(DataError, match=rf"cut{suffix}: truncated or damaged {kind} file .*copy it again"):
        read_rgb(cut)
    assert read_rgb(whole).shape == (120, 160, 3)
    # Data after the end marker (camera trailers) is legal: decoded and accepted.
    trailer = tmp_path / f"trailer{suffix}"
    trailer.write_bytes(data + b"\x00vendor trailer" * 20)
    np.testing.assert_array_equal(read_rgb(trailer), read_rgb(whole))


def test_truncated_tiff_is_refused(tmp_path):
    from PIL import Image

    rgb = np.random.default_rng(1).integers(0, 255, (90, 70, 3), dtype=np.uint8)
    Image.fromarray(rgb).save(tmp_path / "whole.tif")  # Pillow writes the IFD before the strips
    data = (tmp_path / "whole.tif").read_bytes()
    (tmp_path / "cut.tif").write_bytes(data[: len(data) // 3])
    with pytest.raises(DataError, match=r"cut.tif: truncated TIFF file: its image data \(strips\) end at byte "):
        read_rgb(tmp_path / "cut.tif")
    np.testing.assert_array_equal(read_rgb(tmp_path / "whole.tif"), rgb)


def test_truncated_real_tile_part_is_refused(realdata_dir, tmp_path):
    """A Dubai tile8 part cut to a third: refused by name (skips when ../shared/realdata is absent)."""
    part = realdata_dir / "dubai-mbrsc-hitl" / "tile8" / "images" / "image_part_001.jpg"
    if not part.exists():
        pytest.skip(f"{part} not found in the real data folder")
    data = part.read_bytes()
    cut = tmp_path / part.name
    cut.write_bytes(data[: len(data) // 3])
    with pytest.raises(DataError, match=r"image_part_001.jpg: truncated or damaged JPEG file"):
        read_rgb(cut)
    assert read_rgb(part).ndim == 3
