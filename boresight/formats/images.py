"""Image files read defensively: the size comes from the header before any pixel is decoded.

``image_header(data, path)`` parses the container of PNG, BMP, JPEG, TIFF and binary PGM/PPM (P5/P6)
without decoding pixels and returns ``ImageHeader(format, width, height, channels, bit_depth)``
(``channels`` as stored, a palette counting as 3; ``bit_depth`` per sample: 8 or 16). Any other format
is refused with the list of the accepted ones. It refuses, with one ``InputError``: an empty file, a
width or height of 0 or above ``MAX_IMAGE_SIDE_PX`` (100000), more than ``MAX_IMAGE_PIXELS`` (64 Mi px
= 8192 x 8192) pixels, a sample depth other than 8 or 16, a size other than ``expected_size``, and
containers that are truncated or inconsistent:

* PNG: signature, IHDR first (13 bytes, valid colour type / depth / methods), every chunk's length and
  CRC, known critical chunks only, PLTE and tRNS consistent with the colour type, consecutive IDATs,
  IEND last with nothing after it;
* BMP: ``BM``, a known DIB header, 1 plane, 1/4/8/16/24/32 bits per pixel, uncompressed / bit fields
  pixel data that fit in the file, or an RLE4/RLE8 stream that stays in the image and reaches its
  end-of-bitmap code;
* JPEG: SOI, well-formed marker segments, an 8-bit baseline/progressive SOF with a non-zero height, a
  scan, and the EOI marker at the end of the entropy-coded data (a truncated file has none);
* TIFF (both byte orders; BigTIFF refused): the first IFD inside the file, width, length, 8/16-bit
  samples, and every strip or tile inside the file;
* PGM/PPM: binary P5/P6 header, maxval 1..65535 and the whole raster present.

``decode_image(data, path, expected_size=None)`` checks the header first -- a 20000 x 20000 BMP of
1 kB is refused before anything is allocated -- then decodes with ``cv2.imdecode(IMREAD_UNCHANGED)``
(BGRA -> BGR; the result must have the header's size). Nothing is written to stderr: OpenCV's log is
silenced around the call, and the decoders (libpng, libjpeg, libtiff print their errors and warnings
straight to stderr) run with fd 2 redirected to a temporary file: anything they write turns into the
``InputError``. Only IHDR/PLTE/tRNS/IDAT/IEND are handed to libpng. When libpng refuses or warns, the
zlib stream is inflated here (bounded, streaming) to say what is wrong: rows missing or in excess of the
header's, an invalid filter byte, a corrupt or unterminated stream. A good PNG is inflated once, by
libpng.
"""

from __future__ import annotations

import os
import struct
import sys
import tempfile
import threading
import zlib
from contextlib import contextmanager, nullcontext
from typing import NamedTuple

import numpy as np

from ..errors import InputError, quoted
from .image_headers import (
    ACCEPTED_FORMATS,
    MAX_IMAGE_FILE_BYTES,
    MAX_IMAGE_PIXELS,
    MAX_IMAGE_SIDE_PX,
    HeaderError,
    ImageHeader,
    bmp_header,
    check_size,
    jpeg_header,
    pnm_header,
    tiff_header,
)

__all__ = ["ImageHeader", "DamagedImage", "image_header", "decode_image", "MAX_IMAGE_PIXELS", "MAX_IMAGE_SIDE_PX",
           "MAX_IMAGE_FILE_BYTES", "ACCEPTED_FORMATS"]

_PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
_DAMAGE = ("truncated", "corrupt", "empty image file")   # what a HeaderError says of a damaged file


class DamagedImage(InputError):
    """A truncated or corrupt image file (a camera that wrote half a frame: an accident of a test day). The
    solve rejects that camera's point of that acquisition with this reason and goes on; an image of the wrong
    size, larger than the limits (a decompression bomb) or of a format not accepted stays an ``InputError``
    that refuses the session."""
_PNG_CHANNELS = {0: 1, 2: 3, 3: 3, 4: 2, 6: 4}   # stored samples (palette expanded to 3)
_PNG_SAMPLES = {0: 1, 2: 3, 3: 1, 4: 2, 6: 4}    # samples per pixel in the raw rows
_PNG_KEEP = (b"IHDR", b"PLTE", b"tRNS", b"IDAT", b"IEND")
_ADAM7 = ((0, 0, 8, 8), (4, 0, 8, 8), (0, 4, 4, 8), (2, 0, 4, 4), (0, 2, 2, 4), (1, 0, 2, 2), (0, 1, 1, 2))
_INFLATE_STEP = 1 << 20
_FD2_LOCK = threading.Lock()


class _PngLayout(NamedTuple):
    chunks: list          # [(type, start of its data, length)]
    interlace: int
    bits_per_pixel: int


# ------------------------------------------------------------------------------------------------ PNG

def _png_chunks(data: bytes, check_crc: bool = True):
    """[(type, start of data, length)] after validating lengths, CRCs (unless ``check_crc`` is False) and the
    chunk order."""
    chunks, pos, view = [], 8, memoryview(data)   # CRCs over views: no copy of the pixel data
    while pos < len(data):
        if pos + 12 > len(data):
            raise HeaderError("truncated PNG (a chunk is cut off)")
        length, ctype = struct.unpack_from(">I4s", data, pos)
        if length > 0x7FFFFFFF or pos + 12 + length > len(data):
            raise HeaderError(f"truncated or corrupt PNG (chunk {quoted(ctype)} of {length} bytes does not fit)")
        if not ctype.isalpha() or not ctype.isascii():
            raise HeaderError(f"corrupt PNG (chunk type {quoted(ctype)})")
        (crc,) = struct.unpack_from(">I", data, pos + 8 + length)
        if check_crc and zlib.crc32(view[pos + 4:pos + 8 + length]) != crc:
            raise HeaderError(f"corrupt PNG (CRC error in chunk {ctype.decode()})")
        chunks.append((ctype, pos + 8, length))
        pos += 12 + length
        if ctype == b"IEND":
            break
    if not chunks or chunks[-1][0] != b"IEND":
        raise HeaderError("corrupt or truncated PNG (no IEND chunk)")
    if pos != len(data):
        raise HeaderError(f"corrupt PNG ({len(data) - pos} bytes after IEND)")
    return chunks


def _png_header(data: bytes, check_crc: bool = True) -> tuple[ImageHeader, list]:
    chunks = _png_chunks(data, check_crc)
    if chunks[0][0] != b"IHDR" or chunks[0][2] != 13:
        raise HeaderError("corrupt PNG (IHDR is not the first chunk)")
    width, height, depth, ctype, comp, filt, interlace = struct.unpack_from(">IIBBBBB", data, chunks[0][1])
    if ctype not in _PNG_CHANNELS or comp != 0 or filt != 0 or interlace not in (0, 1):
        raise HeaderError(f"corrupt PNG (IHDR colour type {ctype}, methods {comp}/{filt}/{interlace})")
    if depth not in (8, 16) or (ctype == 3 and depth != 8):
        raise HeaderError(f"PNG bit depth {depth}: expected 8-bit visible or 16-bit infrared")
    kinds = [c[0] for c in chunks]
    idat = [i for i, k in enumerate(kinds) if k == b"IDAT"]
    if not idat or idat != list(range(idat[0], idat[-1] + 1)):
        raise HeaderError("corrupt PNG (IDAT chunks missing or not consecutive)")
    for i, (kind, _, length) in enumerate(chunks):
        if kind[:1].isupper() and kind not in _PNG_KEEP:
            raise HeaderError(f"unsupported PNG (unknown critical chunk {kind.decode()})")
        if kind in (b"IHDR", b"IEND") and kinds.count(kind) != 1:
            raise HeaderError(f"corrupt PNG (several {kind.decode()} chunks)")
        if kind == b"PLTE" and (i > idat[0] or kinds.count(kind) != 1 or ctype in (0, 4) or length % 3
                                or not 3 <= length <= 768):
            raise HeaderError("corrupt PNG (invalid PLTE chunk)")
        if kind == b"tRNS":
            n_palette = next((c[2] // 3 for c in chunks if c[0] == b"PLTE"), 0)
            ok = {0: length == 2, 2: length == 6, 3: 0 < length <= n_palette}.get(ctype, False)
            if not ok or i > idat[0] or kinds.count(kind) != 1 or (ctype == 3 and kinds.index(b"PLTE") > i):
                raise HeaderError("corrupt PNG (invalid tRNS chunk)")
    if ctype == 3 and b"PLTE" not in kinds:
        raise HeaderError("corrupt PNG (palette image without PLTE)")
    header = ImageHeader("png", width, height, _PNG_CHANNELS[ctype], depth)
    return header, _PngLayout(chunks, interlace, _PNG_SAMPLES[ctype] * depth)


def _png_rows(width, height, interlace, bits_per_pixel):
    """[(number of rows, bytes per row incl. the filter byte)] of each (Adam7) pass."""
    passes = _ADAM7 if interlace else ((0, 0, 1, 1),)
    out = []
    for x0, y0, dx, dy in passes:
        pw, ph = -(-(width - x0) // dx) if width > x0 else 0, -(-(height - y0) // dy) if height > y0 else 0
        if pw and ph:
            out.append((ph, 1 + (pw * bits_per_pixel + 7) // 8))
    return out


def _check_png_stream(data: bytes, header: ImageHeader, layout: _PngLayout) -> None:
    """Inflate the IDAT stream (bounded, streaming) and check it gives exactly the announced rows with
    filter types 0..4: the precise reason once libpng has refused or warned."""
    segments, start = [], 0
    for rows, stride in _png_rows(header.width, header.height, layout.interlace, layout.bits_per_pixel):
        segments.append((start, rows, stride))
        start += rows * stride
    expected = start
    inflater, produced = zlib.decompressobj(), 0

    def check(out: bytes):
        nonlocal produced
        if produced + len(out) > expected:
            raise HeaderError("corrupt PNG (more image data than the header announces)")
        arr = np.frombuffer(out, np.uint8)
        for seg_start, rows, stride in segments:
            lo = max(0, -(-(produced - seg_start) // stride))
            hi = min(rows, -(-(produced + len(out) - seg_start) // stride))
            if hi > lo and np.any(arr[seg_start + stride * np.arange(lo, hi) - produced] > 4):
                raise HeaderError("corrupt PNG (invalid row filter type)")
        produced += len(out)

    try:
        for kind, pos, length in layout.chunks:
            if kind != b"IDAT":
                continue
            piece = data[pos:pos + length]
            while piece:
                if inflater.eof:
                    raise HeaderError("corrupt PNG (data after the end of the compressed stream)")
                check(inflater.decompress(piece, _INFLATE_STEP))
                piece = inflater.unconsumed_tail
        while not inflater.eof:
            out = inflater.decompress(b"", _INFLATE_STEP)
            if not out:
                break
            check(out)
    except zlib.error as e:
        raise HeaderError(f"corrupt PNG (compressed image data: {e})") from None
    if not inflater.eof or inflater.unused_data:
        raise HeaderError("corrupt or truncated PNG (compressed image data incomplete)")
    if produced != expected:
        raise HeaderError(f"corrupt PNG ({produced} bytes of image data, the header announces {expected})")


def _png_critical(data: bytes, layout: _PngLayout) -> bytes:
    """The PNG of ``data``'s critical chunks (+ tRNS) only, for the decoder (the ancillary chunks are
    CRC-checked by the header parser; libpng need not see them); ``data`` itself when it has no other."""
    if all(kind in _PNG_KEEP for kind, _, _ in layout.chunks):
        return data
    kept = [data[pos - 8:pos + length + 4] for kind, pos, length in layout.chunks if kind in _PNG_KEEP]
    return _PNG_SIGNATURE + b"".join(kept)


# ----------------------------------------------------------------------------------------------- API

def _sniff(data: bytes) -> str:
    if data.startswith(_PNG_SIGNATURE):
        return "png"
    if data[:2] == b"BM":
        return "bmp"
    if data[:3] == b"\xff\xd8\xff":
        return "jpeg"
    if data[:4] in (b"II*\x00", b"MM\x00*", b"II+\x00", b"MM\x00+"):
        return "tiff"
    if data[:2] in (b"P5", b"P6") and data[2:3].isspace():
        return "pnm"
    if data[:2] in (b"P1", b"P2", b"P3", b"P4", b"P7"):
        raise HeaderError(f"not a readable image: netpbm {data[:2].decode()} is not accepted ({ACCEPTED_FORMATS})")
    sample = data[:512]
    if sample and all(32 <= b < 127 or b in b"\t\r\n" for b in sample):
        raise HeaderError(f"not a readable image: it is a text file (accepted formats: {ACCEPTED_FORMATS})")
    raise HeaderError(f"not a readable image: unknown or unsupported format (accepted: {ACCEPTED_FORMATS})")


def image_header(data: bytes, path, *, expected_size: tuple[int, int] | None = None) -> ImageHeader:
    """Width, height, channels and bit depth from the header of ``data`` (module docstring), without
    decoding pixels. ``expected_size`` = (width, height) the image must have. InputError otherwise."""
    return _header(data, path, expected_size)[0]


def _header(data, path, expected_size, check_crc=True):
    try:
        if not data:
            raise HeaderError("empty image file (0 bytes)")
        fmt = _sniff(data)
        extra = None
        if fmt == "png":
            header, extra = _png_header(data, check_crc)
        else:
            header = {"bmp": bmp_header, "jpeg": jpeg_header, "tiff": tiff_header, "pnm": pnm_header}[fmt](data)
        if header.width == 0 or header.height == 0:
            raise HeaderError(f"image of {header.width}x{header.height} px")
        check_size(header.width, header.height)
        if header.bit_depth not in (8, 16):
            raise HeaderError(f"{header.bit_depth}-bit samples: expected 8-bit visible or 16-bit infrared")
    except HeaderError as e:
        raise (DamagedImage if str(e).startswith(_DAMAGE) else InputError)(str(e), file=path) from None
    if expected_size is not None and (header.width, header.height) != tuple(expected_size):
        raise InputError(f"image is {header.width}x{header.height} px, expected {expected_size[0]}x"
                         f"{expected_size[1]}", file=path)
    return header, extra


@contextmanager
def _quiet_opencv(capture_fd2: bool):
    """OpenCV's log silenced; with ``capture_fd2``, fd 2 goes to a temporary file whose text is
    appended to the yielded list (libjpeg prints its warnings straight to stderr). The redirection is
    process-wide: a lock keeps two of them from interleaving (which would leave fd 2 pointing at a
    closed file); anything another thread writes to stderr meanwhile is captured too."""
    import cv2.utils.logging as cvlog

    captured: list[str] = []
    with _FD2_LOCK if capture_fd2 else nullcontext():
        level = cvlog.getLogLevel()
        cvlog.setLogLevel(cvlog.LOG_LEVEL_SILENT)
        saved = tmp = None
        try:
            if capture_fd2:
                try:
                    if sys.stderr is not None:
                        sys.stderr.flush()
                    tmp = tempfile.TemporaryFile()
                    saved = os.dup(2)
                    os.dup2(tmp.fileno(), 2)
                except OSError:  # no fd 2 to redirect: decode without capturing
                    saved = None
            yield captured
        finally:
            if saved is not None:
                os.dup2(saved, 2)
                os.close(saved)
            if tmp is not None:
                tmp.seek(0)
                captured.append(tmp.read(4096).decode("utf-8", "replace"))
                tmp.close()
            cvlog.setLogLevel(level)


def decode_image(data: bytes, path, expected_size: tuple[int, int] | None = None, *,
                 header_checked: bool = False) -> np.ndarray:
    """Decode ``data`` (the bytes of the image file ``path``) after checking its header: an 8/16-bit
    mono or BGR array of the header's size (BGRA -> BGR). InputError for anything else.
    ``header_checked``: :func:`image_header` has already accepted these very bytes (the session loader's,
    verified by their SHA-256): a PNG's chunk CRCs are not computed again (libpng checks those of the
    chunks it is given)."""
    import cv2

    header, extra = _header(data, path, expected_size, check_crc=not header_checked)
    payload = _png_critical(data, extra) if header.format == "png" else data
    with _quiet_opencv(True) as captured:
        try:
            img = cv2.imdecode(np.frombuffer(payload, np.uint8), cv2.IMREAD_UNCHANGED)
        except cv2.error:
            img = None
    said = " ".join("".join(captured).split())
    if header.format == "png" and (said or img is None):
        try:  # libpng complained: say what is wrong with the compressed rows
            _check_png_stream(data, header, extra)
        except HeaderError as e:
            raise DamagedImage(str(e), file=path) from None
    name = header.format.upper()
    if said:
        raise DamagedImage(f"corrupt {name} data ({said[:160]})", file=path)
    if img is None or img.size == 0:
        raise DamagedImage(f"corrupt or truncated {name}: it could not be decoded", file=path)
    if img.shape[:2] != (header.height, header.width):
        raise DamagedImage(f"{name} decodes to {img.shape[1]}x{img.shape[0]} px but its header says "
                         f"{header.width}x{header.height}", file=path)
    if img.dtype not in (np.uint8, np.uint16):
        raise InputError(f"{name} decodes to {img.dtype} samples: expected 8 or 16 bits", file=path)
    if img.ndim == 3 and img.shape[2] == 4:
        img = cv2.cvtColor(img, cv2.COLOR_BGRA2BGR)
    elif img.ndim == 3 and img.shape[2] == 2:
        img = img[:, :, 0].copy()
    return img
