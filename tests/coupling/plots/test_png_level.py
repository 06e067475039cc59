"""PNG figures are written with a faster zlib level (coupling.plots._figure.PNG_COMPRESS_LEVEL):
the same pixels as matplotlib's default PNG, and the stream says which level class wrote it."""

import io
import struct

import numpy as np
from PIL import Image

from coupling.plots._figure import pyplot, save


def _first_idat(data: bytes) -> bytes:
    pos = 8  # after the PNG signature: chunks of length, type, data, CRC
    while pos < len(data):
        length, kind = struct.unpack(">I4s", data[pos : pos + 8])
        if kind == b"IDAT":
            return data[pos + 8 : pos + 8 + length]
        pos += 12 + length
    raise AssertionError("no IDAT chunk")


def test_same_pixels_faster_zlib_level(tmp_path):
    plt = pyplot()
    pngs = {}
    for name in ("default", "ours"):
        fig, ax = plt.subplots(figsize=(3, 2))
        ax.plot(np.linspace(0, 1, 50), np.linspace(0, 1, 50) ** 2, label="x²")
        ax.legend()
        if name == "default":
            buf = io.BytesIO()
            fig.savefig(buf, format="png", dpi=100, bbox_inches="tight")
            plt.close(fig)
            pngs[name] = buf.getvalue()
        else:
            pngs[name] = save(fig, tmp_path / "f.png", dpi=100).read_bytes()
    a, b = (np.asarray(Image.open(io.BytesIO(pngs[k]))) for k in ("default", "ours"))
    np.testing.assert_array_equal(a, b)
    # zlib header (RFC 1950): FLEVEL, the top two bits of the second byte: 2 = level 6 (default), 1 = levels 2-5
    assert _first_idat(pngs["default"])[1] >> 6 == 2
    assert _first_idat(pngs["ours"])[1] >> 6 == 1
