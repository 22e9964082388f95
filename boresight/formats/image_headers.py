"""Image containers' headers: the size, channels and sample depth an image file announces, read without
decoding a pixel (BMP, JPEG, TIFF, binary PGM/PPM; PNG, whose checks the decoder shares, is in
:mod:`boresight.formats.images`), and the size limits every image is held to. What each parser checks is
listed in :mod:`boresight.formats.images`."""

from __future__ import annotations

import struct
from dataclasses import dataclass

import numpy as np

__all__ = ["ImageHeader", "HeaderError", "unpack", "check_size", "bmp_header", "jpeg_header", "tiff_header",
           "pnm_header", "MAX_IMAGE_PIXELS", "MAX_IMAGE_SIDE_PX", "MAX_IMAGE_FILE_BYTES", "ACCEPTED_FORMATS"]

MAX_IMAGE_PIXELS = 8192 * 8192          # 64 Mi px: 512 MiB decoded at worst (16-bit RGBA)
MAX_IMAGE_SIDE_PX = 100_000             # either side
MAX_IMAGE_FILE_BYTES = 600_000_000      # for callers reading the file (read_regular_file)
ACCEPTED_FORMATS = "PNG, BMP, JPEG, TIFF, PGM/PPM (binary P5/P6)"

_JPEG_SOF = {0xC0, 0xC1, 0xC2, 0xC3, 0xC5, 0xC6, 0xC7, 0xC9, 0xCA, 0xCB, 0xCD, 0xCE, 0xCF}


@dataclass(frozen=True)
class ImageHeader:
    """What an image file's header announces."""

    format: str      # "png", "bmp", "jpeg", "tiff", "pnm"
    width: int
    height: int
    channels: int
    bit_depth: int   # bits per sample


class HeaderError(Exception):
    """A header problem; ``images.image_header`` turns it into an ``InputError`` naming the file."""


def unpack(fmt, data, offset):
    """``struct.unpack_from(fmt, data, offset)``, a ``HeaderError`` when the bytes are not all there."""
    size = struct.calcsize(fmt)
    if offset < 0 or offset + size > len(data):
        raise HeaderError("truncated header")
    return struct.unpack_from(fmt, data, offset)


def check_size(width, height):
    """A ``HeaderError`` when an announced size exceeds the limits (before anything is allocated)."""
    if width > MAX_IMAGE_SIDE_PX or height > MAX_IMAGE_SIDE_PX or width * height > MAX_IMAGE_PIXELS:
        raise HeaderError(f"image of {width}x{height} px is larger than the limit ({MAX_IMAGE_PIXELS} px, "
                          f"{MAX_IMAGE_SIDE_PX} px a side)")


# ------------------------------------------------------------------------------------------------ BMP

def bmp_header(data: bytes) -> ImageHeader:
    offset, dib = unpack("<I", data, 10)[0], unpack("<I", data, 14)[0]
    if dib == 12:
        width, height, planes, bpp = unpack("<HHHH", data, 18)
        compression, top_down = 0, False
    elif dib in (40, 52, 56, 64, 108, 124):
        width, height, planes, bpp, compression = unpack("<iiHHI", data, 18)
        top_down, height = height < 0, abs(height)
    else:
        raise HeaderError(f"unsupported BMP (DIB header of {dib} bytes)")
    if planes != 1 or bpp not in (1, 4, 8, 16, 24, 32) or compression not in (0, 1, 2, 3, 6):
        raise HeaderError(f"unsupported BMP ({planes} planes, {bpp} bits per pixel, compression {compression})")
    if width <= 0 or height <= 0:
        raise HeaderError(f"BMP of {width}x{height} px")
    check_size(width, height)
    if offset < 14 + dib or offset > len(data):
        raise HeaderError("corrupt BMP (pixel data offset outside the file)")
    if compression in (1, 2):
        if (compression, bpp) not in ((1, 8), (2, 4)) or top_down:
            raise HeaderError("corrupt BMP (RLE compression with this bit depth or orientation)")
        _check_rle(data, offset, width, height, bpp)
    else:
        need = ((width * bpp + 31) // 32) * 4 * height
        if len(data) - offset < need:
            raise HeaderError(f"truncated BMP (pixel data needs {need} bytes, the file has {len(data) - offset})")
    channels = 4 if bpp == 32 else 1 if bpp <= 8 and _bmp_gray_palette(data, dib, bpp) else 3
    return ImageHeader("bmp", width, height, channels, 8)


def _bmp_gray_palette(data, dib, bpp) -> bool:
    """Whether the colour table is all grey (OpenCV then decodes to one channel)."""
    entry = 3 if dib == 12 else 4
    used = unpack("<I", data, 46)[0] if dib >= 40 else 0
    n = min(used or 1 << bpp, 1 << bpp)
    table = data[14 + dib:14 + dib + entry * n]
    if len(table) < entry * n:
        raise HeaderError("truncated BMP (colour table)")
    t = np.frombuffer(table, np.uint8).reshape(n, entry)
    return bool(np.all(t[:, 0] == t[:, 1]) and np.all(t[:, 1] == t[:, 2]))


def _check_rle(data, pos, width, height, bpp):
    """Walk an RLE8/RLE4 stream: it must stay inside the image and end with the end-of-bitmap code."""
    x = y = 0
    while pos + 2 <= len(data):
        count, value = data[pos], data[pos + 1]
        pos += 2
        if count:
            x += count
        elif value == 0:
            x, y = 0, y + 1
        elif value == 1:
            return
        elif value == 2:
            if pos + 2 > len(data):
                break
            x, y = x + data[pos], y + data[pos + 1]
            pos += 2
        else:
            nbytes = value if bpp == 8 else (value + 1) // 2
            pos += nbytes + (nbytes & 1)
            x += value
        if x > width or y > height:
            raise HeaderError("corrupt BMP (RLE data outside the image)")
    raise HeaderError("truncated BMP (RLE data without its end-of-bitmap code)")


# ----------------------------------------------------------------------------------------------- JPEG

def jpeg_header(data: bytes) -> ImageHeader:
    pos, sof, scans = 2, None, 0
    while True:
        if pos + 2 > len(data):
            raise HeaderError("truncated JPEG (no end-of-image marker)")
        if data[pos] != 0xFF:
            raise HeaderError(f"corrupt JPEG (no marker at byte {pos})")
        marker = data[pos + 1]
        if marker == 0xFF:  # fill byte
            pos += 1
            continue
        pos += 2
        if marker == 0xD9:
            break
        if marker in (0x01, *range(0xD0, 0xD8)):
            continue
        if marker == 0xD8 or marker == 0x00:
            raise HeaderError("corrupt JPEG (unexpected marker)")
        (length,) = unpack(">H", data, pos)
        if length < 2 or pos + length > len(data):
            raise HeaderError("truncated JPEG (a marker segment is cut off)")
        if marker in _JPEG_SOF:
            if sof is not None:
                raise HeaderError("corrupt JPEG (several frame headers)")
            sof = (marker, *unpack(">BHHB", data, pos + 2))
        pos += length
        if marker == 0xDA:
            if sof is None:
                raise HeaderError("corrupt JPEG (scan before the frame header)")
            scans += 1
            pos = _skip_entropy_data(data, pos)
    if sof is None or not scans:
        raise HeaderError("corrupt JPEG (no frame header or no scan)")
    marker, precision, height, width, components = sof
    if marker not in (0xC0, 0xC1, 0xC2):
        raise HeaderError(f"unsupported JPEG (SOF{marker - 0xC0}: lossless, hierarchical or arithmetic coding)")
    if precision != 8:
        raise HeaderError(f"unsupported JPEG ({precision}-bit samples; 8-bit only)")
    if width == 0 or height == 0 or components not in (1, 3, 4):
        raise HeaderError(f"JPEG of {width}x{height} px with {components} components")
    return ImageHeader("jpeg", width, height, 1 if components == 1 else 3, 8)


def _skip_entropy_data(data: bytes, pos: int) -> int:
    """Position of the first marker after entropy-coded data (stuffed FF00 and RSTn are data)."""
    while True:
        pos = data.find(b"\xff", pos)
        if pos < 0 or pos + 1 >= len(data):
            raise HeaderError("truncated JPEG (no end-of-image marker)")
        nxt = data[pos + 1]
        if nxt == 0x00 or 0xD0 <= nxt <= 0xD7 or nxt == 0xFF:
            pos += 1 if nxt == 0xFF else 2
            continue
        return pos


# ----------------------------------------------------------------------------------------------- TIFF

def tiff_header(data: bytes) -> ImageHeader:
    order = "<" if data[:2] == b"II" else ">"
    magic, ifd = unpack(order + "HI", data, 2)
    if magic == 43:
        raise HeaderError("unsupported TIFF (BigTIFF)")
    (n,) = unpack(order + "H", data, ifd)
    if n == 0 or ifd + 2 + 12 * n + 4 > len(data):
        raise HeaderError("truncated TIFF (first IFD outside the file)")
    tags = {}
    for k in range(n):  # only SHORT and LONG tags matter here
        tag, typ, count, raw = unpack(order + "HHI4s", data, ifd + 2 + 12 * k)
        if typ not in (3, 4) or count == 0:
            continue
        width = (2 if typ == 3 else 4) * count
        if count > 1_000_000:
            raise HeaderError(f"corrupt TIFF (tag {tag} with {count} values)")
        where = ifd + 2 + 12 * k + 8 if width <= 4 else unpack(order + "I", raw, 0)[0]
        if where + width > len(data):
            raise HeaderError(f"truncated TIFF (tag {tag} values outside the file)")
        tags[tag] = np.frombuffer(data, np.dtype(order + ("u2" if typ == 3 else "u4")), count, where).astype(np.int64)
    if 256 not in tags or 257 not in tags:
        raise HeaderError("corrupt TIFF (no image width or length)")
    width, height = int(tags[256][0]), int(tags[257][0])
    spp = int(tags.get(277, [1])[0])
    bits = tags.get(258, np.array([1]))
    if width == 0 or height == 0:
        raise HeaderError(f"TIFF of {width}x{height} px")
    check_size(width, height)
    if len(set(bits.tolist())) != 1 or int(bits[0]) not in (8, 16) or not 1 <= spp <= 4:
        raise HeaderError(f"unsupported TIFF ({spp} samples of {bits.tolist()} bits; 8 or 16 bits expected)")
    offsets, counts = (tags.get(273), tags.get(279)) if 273 in tags else (tags.get(324), tags.get(325))
    if offsets is None or counts is None or len(offsets) != len(counts):
        raise HeaderError("corrupt TIFF (no strip or tile offsets and byte counts)")
    if np.any(offsets + counts > len(data)):
        raise HeaderError("truncated TIFF (image data outside the file)")
    return ImageHeader("tiff", width, height, spp, int(bits[0]))


# ------------------------------------------------------------------------------------------------ PNM

def pnm_header(data: bytes) -> ImageHeader:
    fields, pos = [], 2
    while len(fields) < 3:
        while pos < len(data) and (data[pos:pos + 1].isspace() or data[pos] == 0x23):
            if data[pos] == 0x23:  # comment to the end of the line
                end = data.find(b"\n", pos)
                pos = len(data) if end < 0 else end
            pos += 1
        start = pos
        while pos < len(data) and 0x30 <= data[pos] <= 0x39 and pos - start < 10:
            pos += 1
        if pos == start or pos >= len(data) or not data[pos:pos + 1].isspace():
            raise HeaderError("corrupt PGM/PPM header")
        fields.append(int(data[start:pos]))
    width, height, maxval = fields
    if width == 0 or height == 0 or not 1 <= maxval <= 65535:
        raise HeaderError(f"PGM/PPM of {width}x{height} px, maxval {maxval}")
    check_size(width, height)
    channels = 1 if data[1:2] == b"5" else 3
    need = width * height * channels * (1 if maxval < 256 else 2)
    if len(data) - pos - 1 < need:
        raise HeaderError(f"truncated PGM/PPM (the raster needs {need} bytes, the file has {len(data) - pos - 1})")
    return ImageHeader("pnm", width, height, channels, 8 if maxval < 256 else 16)
