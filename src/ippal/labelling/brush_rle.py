"""Label Studio's brush masks: the run-length code of its ``BrushLabels`` results (``"format": "rle"``).

Label Studio stores a brush region as the RGBA pixels of a mask, ``H * W * 4`` bytes in row-major
order, packed with the bit-level run-length code of ``@thi.ng/rle-pack`` (the code its front end
and its converter use). The packed stream, most significant bit first:

* a header: the number of values (32 bits), the word size minus one (5 bits; 8-bit words here) and
  four run-length field sizes minus one (4 bits each; Label Studio uses 3, 4, 8 and 16 bits);
* then records until all values are out: a flag bit, a 2-bit index choosing one of the four field
  sizes, a count ``n - 1`` in that many bits, then either one word repeated ``n`` times (flag 1) or
  ``n`` literal words (flag 0).

:func:`encode` writes repeat records only (any value run of length ``n`` is one or more records);
:func:`decode` reads both kinds. The mask of a region is its alpha channel (:func:`mask_to_rle`,
:func:`rle_to_mask`).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ippal.core.errors import DataError

WORD_BITS = 8
RUN_BITS = (3, 4, 8, 16)
"""Field sizes of the run lengths, as Label Studio writes them."""

_MAX_RUN = 1 << RUN_BITS[-1]


def encode(values: np.ndarray) -> list[int]:
    """Pack ``values`` (1-D uint8) into the rle-pack byte stream; a list of ints 0..255."""
    values = np.asarray(values, dtype=np.uint8).ravel()
    n = len(values)
    bits = [f"{n:032b}", f"{WORD_BITS - 1:05b}", *(f"{size - 1:04b}" for size in RUN_BITS)]
    if n:
        starts = np.flatnonzero(np.diff(values.astype(np.int16))) + 1
        starts = np.concatenate([[0], starts])
        lengths = np.diff(np.concatenate([starts, [n]]))
        for start, length in zip(starts.tolist(), lengths.tolist(), strict=True):
            word = f"{int(values[start]):08b}"
            while length > 0:
                run = min(length, _MAX_RUN)
                index = next(k for k, size in enumerate(RUN_BITS) if run - 1 < (1 << size))
                bits.append(f"1{index:02b}{run - 1:0{RUN_BITS[index]}b}{word}")
                length -= run
    stream = "".join(bits)
    stream += "0" * (-len(stream) % 8)
    packed = np.packbits(np.frombuffer(stream.encode("ascii"), np.uint8) - ord("0"))
    return packed.tolist()


def decode(rle: Sequence[int], where: object = "rle") -> np.ndarray:
    """Unpack an rle-pack byte stream into its values (1-D uint8); a bad stream raises :class:`DataError`."""
    try:
        data = np.asarray(rle, dtype=np.int64)
    except (TypeError, ValueError):
        raise DataError(where, "brush mask 'rle' is not a list of integers") from None
    if data.ndim != 1 or len(data) < 6 or (data < 0).any() or (data > 255).any():
        raise DataError(where, "brush mask 'rle' must be a list of at least 6 bytes (integers 0..255)")
    stream = "".join(str(b) for b in np.unpackbits(data.astype(np.uint8)).tolist())
    pos = 0

    def read(count: int) -> int:
        nonlocal pos
        if pos + count > len(stream):
            raise DataError(where, f"brush mask 'rle' is truncated (needs more than its {len(data)} bytes)")
        value = int(stream[pos : pos + count], 2)
        pos += count
        return value

    num = read(32)
    word = read(5) + 1
    sizes = [read(4) + 1 for _ in range(4)]
    if word != WORD_BITS:
        raise DataError(where, f"brush mask 'rle' has {word}-bit words; expected {WORD_BITS}-bit (RGBA bytes)")
    out = np.zeros(num, np.uint8)
    i = 0
    while i < num:
        repeat = read(1)
        j = i + 1 + read(sizes[read(2)])
        if j > num:
            raise DataError(where, f"brush mask 'rle' runs past its declared {num} values")
        if repeat:
            out[i:j] = read(word)
        else:
            for k in range(i, j):
                out[k] = read(word)
        i = j
    return out


def mask_to_rle(mask: np.ndarray) -> list[int]:
    """A boolean mask ``(H, W)`` as a Label Studio brush ``rle`` (RGBA, 255 where set, 0 elsewhere)."""
    rgba = np.repeat(np.asarray(mask, bool).astype(np.uint8)[:, :, None] * 255, 4, axis=2)
    return encode(rgba.ravel())


def rle_to_mask(rle: Sequence[int], height: int, width: int, where: object = "rle") -> np.ndarray:
    """The boolean mask ``(H, W)`` of a Label Studio brush ``rle``: alpha at least 128 (half opaque)."""
    values = decode(rle, where)
    if len(values) != height * width * 4:
        raise DataError(
            where,
            f"brush mask holds {len(values)} values; a {width}x{height} px image needs {height * width * 4} "
            "(RGBA per pixel)",
        )
    return values.reshape(height, width, 4)[:, :, 3] >= 128
