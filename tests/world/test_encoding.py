import numpy as np
import pytest

from ippal.core.errors import DataError
from ippal.world.classes import IGNORE_INDEX, POTSDAM_COLOURS
from ippal.world.encoding import ColourEncoding, IndexEncoding


def test_colour_round_trip_and_ignore():
    enc = ColourEncoding(POTSDAM_COLOURS, ignore_colours=((0, 0, 0),))
    labels = np.array([[0, 1, 2], [3, 4, 5], [IGNORE_INDEX, 0, 1]], np.uint8)
    rgb = enc.encode(labels)
    np.testing.assert_array_equal(enc.decode(rgb, "mask.png"), labels)


def test_unknown_colour_names_file_colour_and_pixel_count():
    enc = ColourEncoding(POTSDAM_COLOURS)
    rgb = enc.encode(np.zeros((4, 4), np.uint8))
    rgb[0, :3] = (12, 34, 56)
    with pytest.raises(DataError, match=r"mask\.png: unknown label colour\(s\): RGB\(12,34,56\) x 3 px"):
        enc.decode(rgb, "mask.png")


def test_index_mapping_merges_and_ignores():
    enc = IndexEncoding(3, mapping={10: 0, 11: 0, 20: 1, 30: 2}, ignore_values=(0,))
    raw = np.array([[10, 11, 20], [30, 0, 20]], np.uint8)
    np.testing.assert_array_equal(enc.decode(raw, "a.png"), [[0, 0, 1], [2, IGNORE_INDEX, 1]])


def test_unknown_index_reported():
    enc = IndexEncoding(3)
    raw = np.array([[0, 1, 7, 7]], np.uint8)
    with pytest.raises(DataError, match=r"a\.png: unknown label index value\(s\): 7 x 2 px"):
        enc.decode(raw, "a.png")


def test_index_mask_with_colours_is_rejected():
    enc = IndexEncoding(3)
    raw = np.zeros((2, 2, 3), np.uint8)
    raw[0, 0] = (1, 2, 0)
    with pytest.raises(DataError, match="colour-coded"):
        enc.decode(raw, "m.png")
