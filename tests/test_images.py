"""Image headers and decoding against hostile files: decompression bombs, truncation, corrupt CRCs and
entropy data, zero sizes, text named .png -- exactly one InputError each, no allocation of the declared
size, nothing on stderr. Valid files come from independent encoders (Pillow, a PNG encoder written here)
and must decode to the pixels they were made from.

The hostile samples in tests/data/bad/ are made by ``hostile_samples()`` below (a test checks they still
are), so the corpus can be regenerated and its bytes are documented.
"""

from __future__ import annotations

import io
import json
import struct
import subprocess
import sys
import textwrap
import tracemalloc
import zlib
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from boresight.errors import InputError
from boresight.formats.images import MAX_IMAGE_PIXELS, ImageHeader, decode_image, image_header

BAD = Path(__file__).parent / "data" / "bad"
RNG = np.random.default_rng(17)
GRAY8 = RNG.integers(0, 256, (37, 53)).astype(np.uint8)
GRAY16 = RNG.integers(0, 65536, (37, 53)).astype(np.uint16)
RGB8 = RNG.integers(0, 256, (37, 53, 3)).astype(np.uint8)
RGB16 = RNG.integers(0, 65536, (37, 53, 3)).astype(np.uint16)


def pil(img: Image.Image, fmt: str, **kw) -> bytes:
    b = io.BytesIO()
    img.save(b, fmt, **kw)
    return b.getvalue()


def chunk(kind: bytes, body: bytes) -> bytes:
    return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body))


def png(img: np.ndarray, *, interlace=False, filter_byte=0, idat=None, ihdr=None, extra=b"") -> bytes:
    """A PNG written here (not by OpenCV or Pillow): gray or RGB, 8 or 16 bit, filter 0 rows, Adam7."""
    h, w = img.shape[:2]
    depth = 16 if img.dtype == np.uint16 else 8
    ctype = 0 if img.ndim == 2 else 2
    passes = ((0, 0, 8, 8), (4, 0, 8, 8), (0, 4, 4, 8), (2, 0, 4, 4), (0, 2, 2, 4), (1, 0, 2, 2), (0, 1, 1, 2))
    raw = b""
    for x0, y0, dx, dy in passes if interlace else ((0, 0, 1, 1),):
        sub = img[y0::dy, x0::dx]
        if sub.size:
            for line in sub:
                raw += bytes([filter_byte]) + line.astype(">u2" if depth == 16 else np.uint8).tobytes()
    ihdr = ihdr or struct.pack(">IIBBBBB", w, h, depth, ctype, 0, 0, int(interlace))
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + extra + chunk(b"IDAT", idat or zlib.compress(raw))
            + chunk(b"IEND", b""))


def bmp_header(width, height, bpp=24, size=None) -> bytes:
    """BITMAPFILEHEADER + BITMAPINFOHEADER (40 bytes), pixel data at offset 54."""
    row = ((width * bpp + 31) // 32) * 4
    size = size if size is not None else 54 + row * abs(height)
    return (b"BM" + struct.pack("<IHHI", size, 0, 0, 54)
            + struct.pack("<IiiHHIIiiII", 40, width, height, 1, bpp, 0, row * abs(height), 2835, 2835, 0, 0))


def corrupt_entropy_jpeg() -> bytes:
    """A structurally valid JPEG whose scan data are damaged: libjpeg decodes it with a warning."""
    b = bytearray(pil(Image.fromarray(RGB8), "JPEG", quality=90))
    sos = b.index(b"\xff\xda")
    start = sos + 2 + int.from_bytes(b[sos + 2:sos + 4], "big")
    for k in range(start + 20, start + 80, 3):
        if b[k] not in (0xFF, 0xAA) and b[k - 1] != 0xFF:
            b[k] ^= 0x55
    return bytes(b)


def hostile_samples() -> dict[str, bytes]:
    good_png = png(RGB8)
    good_bmp = pil(Image.fromarray(RGB8), "BMP")
    good_jpg = pil(Image.fromarray(RGB8), "JPEG")
    bad_crc = bytearray(good_png)
    bad_crc[60] ^= 0x01  # inside IDAT, CRC left as it was
    raw_bad_zlib = bytearray(zlib.compress(b"\x00" * 100))
    raw_bad_zlib[1] ^= 0xFF  # the zlib header check fails
    return {
        "bomb-20000x20000.bmp": bmp_header(20000, 20000) + bytes(1080 - 54),
        "bomb-8192x8192-truncated.bmp": bmp_header(8192, 8192) + bytes(1080 - 54),
        "huge-ihdr-100000x100000.png": png(GRAY8, ihdr=struct.pack(">IIBBBBB", 100000, 100000, 8, 0, 0, 0, 0)),
        "zero-width.png": png(GRAY8, ihdr=struct.pack(">IIBBBBB", 0, 37, 8, 0, 0, 0, 0)),
        "zero-height.bmp": bmp_header(53, 0),
        "empty.png": b"",
        "text.png": b"This is not an image, just some text someone saved as .png\n",
        "truncated.png": good_png[:len(good_png) // 2],
        "truncated.bmp": good_bmp[:len(good_bmp) // 2],
        "truncated.jpg": good_jpg[:len(good_jpg) // 2],
        "bad-crc.png": bytes(bad_crc),
        "corrupt-zlib-valid-crc.png": png(GRAY8, idat=bytes(raw_bad_zlib)),
        "short-idat-valid-crc.png": png(GRAY8, idat=zlib.compress(b"\x00" * 100)),
        "bad-filter-byte.png": png(GRAY8, filter_byte=7),
        "bit-depth-1.png": png(GRAY8, ihdr=struct.pack(">IIBBBBB", 53, 37, 1, 0, 0, 0, 0)),
        "corrupt-entropy.jpg": corrupt_entropy_jpeg(),
        "truncated.tif": pil(Image.fromarray(RGB8), "TIFF")[:3000],
        "gif-named.png": pil(Image.fromarray(GRAY8), "GIF"),
    }


# made without Pillow (whose encoders may change between versions): byte-for-byte reproducible
DETERMINISTIC = ("bomb-20000x20000.bmp", "bomb-8192x8192-truncated.bmp", "huge-ihdr-100000x100000.png",
                 "zero-width.png", "zero-height.bmp", "empty.png", "text.png", "truncated.png", "bad-crc.png",
                 "corrupt-zlib-valid-crc.png", "short-idat-valid-crc.png", "bad-filter-byte.png", "bit-depth-1.png")


def test_stored_samples_are_what_the_generator_makes():
    made = hostile_samples()
    assert {p.name for p in BAD.glob("image-*")} == {f"image-{n}" for n in made}
    for name in DETERMINISTIC:
        assert (BAD / f"image-{name}").read_bytes() == made[name], name


def test_the_bomb_is_what_it_claims():
    data = (BAD / "image-bomb-20000x20000.bmp").read_bytes()
    assert len(data) == 1080 and data[:2] == b"BM"
    assert struct.unpack_from("<ii", data, 18) == (20000, 20000) and struct.unpack_from("<H", data, 28) == (24,)


@pytest.mark.parametrize("name,make,expected", [
    ("png gray 8", lambda: pil(Image.fromarray(GRAY8), "PNG"), ("png", 1, 8)),
    ("png gray 16", lambda: pil(Image.fromarray(GRAY16), "PNG"), ("png", 1, 16)),
    ("png rgb", lambda: pil(Image.fromarray(RGB8), "PNG"), ("png", 3, 8)),
    ("png rgba", lambda: pil(Image.fromarray(RGB8).convert("RGBA"), "PNG"), ("png", 4, 8)),
    ("png palette", lambda: pil(Image.fromarray(RGB8).quantize(40), "PNG"), ("png", 3, 8)),
    ("bmp rgb", lambda: pil(Image.fromarray(RGB8), "BMP"), ("bmp", 3, 8)),
    ("bmp gray", lambda: pil(Image.fromarray(GRAY8), "BMP"), ("bmp", 1, 8)),
    ("bmp rle8", lambda: pil(Image.fromarray(GRAY8), "BMP", compression=1), ("bmp", 1, 8)),
    ("jpeg", lambda: pil(Image.fromarray(RGB8), "JPEG"), ("jpeg", 3, 8)),
    ("jpeg progressive", lambda: pil(Image.fromarray(RGB8), "JPEG", progressive=True), ("jpeg", 3, 8)),
    ("jpeg gray", lambda: pil(Image.fromarray(GRAY8), "JPEG"), ("jpeg", 1, 8)),
    ("tiff rgb", lambda: pil(Image.fromarray(RGB8), "TIFF"), ("tiff", 3, 8)),
    ("tiff lzw", lambda: pil(Image.fromarray(RGB8), "TIFF", compression="tiff_lzw"), ("tiff", 3, 8)),
    ("tiff 16 deflate", lambda: pil(Image.fromarray(GRAY16), "TIFF", compression="tiff_adobe_deflate"),
     ("tiff", 1, 16)),
    ("ppm", lambda: pil(Image.fromarray(RGB8), "PPM"), ("pnm", 3, 8)),
    ("pgm 16", lambda: pil(Image.fromarray(GRAY16), "PPM"), ("pnm", 1, 16)),
])
def test_headers_of_files_from_pillow(name, make, expected, capfd):
    data = make()
    fmt, channels, depth = expected
    assert image_header(data, name) == ImageHeader(fmt, 53, 37, channels, depth)
    img = decode_image(data, name, expected_size=(53, 37))
    assert img.shape[:2] == (37, 53) and img.dtype == (np.uint16 if depth == 16 else np.uint8)
    assert (img.ndim == 2) == (channels == 1)
    if fmt != "jpeg":  # lossless: the pixels Pillow reads back (BGR order here)
        im = Image.open(io.BytesIO(data))
        ref = np.array(im.convert("RGB") if im.mode in ("P", "RGBA") else im)
        ref = ref[..., 0] if img.ndim == 2 and ref.ndim == 3 else ref[..., ::-1] if ref.ndim == 3 else ref
        np.testing.assert_array_equal(img, ref)
    assert capfd.readouterr().err == ""


def test_big_endian_tiff_written_here():
    # 'MM' TIFF, one strip of 8-bit gray, made by hand
    h, w = 5, 7
    pix = (np.arange(h * w) % 256).astype(np.uint8).reshape(h, w)
    data_at = 8 + 2 + 12 * 8 + 4  # header, IFD of 8 entries, next-IFD offset
    entries = [(256, 3, 1, w), (257, 3, 1, h), (258, 3, 1, 8), (259, 3, 1, 1), (262, 3, 1, 1), (273, 4, 1, data_at),
               (277, 3, 1, 1), (279, 4, 1, h * w)]
    ifd = struct.pack(">H", len(entries)) + b"".join(
        struct.pack(">HHI", t, typ, c) + (struct.pack(">HH", v, 0) if typ == 3 else struct.pack(">I", v))
        for t, typ, c, v in entries) + b"\x00\x00\x00\x00"
    data = b"MM\x00*" + struct.pack(">I", 8) + ifd + pix.tobytes()
    assert image_header(data, "be.tif") == ImageHeader("tiff", w, h, 1, 8)
    np.testing.assert_array_equal(decode_image(data, "be.tif"), pix)


@pytest.mark.parametrize("img", [GRAY8, GRAY16, RGB8, RGB16], ids=["g8", "g16", "rgb8", "rgb16"])
@pytest.mark.parametrize("interlace", [False, True])
def test_png_written_here_decodes_to_its_pixels(img, interlace):
    for h, w in ((1, 1), (3, 5), (9, 17), (37, 53)):
        sub = img[:h, :w]
        out = decode_image(png(sub, interlace=interlace), "x.png", expected_size=(w, h))
        np.testing.assert_array_equal(out, sub[..., ::-1] if sub.ndim == 3 else sub)


def test_png_ancillary_chunks_are_kept_out_of_libpng_but_checked(capfd):
    # a broken iCCP profile makes libpng warn; it is not handed to libpng, but its CRC is still checked
    text = chunk(b"tEXt", b"Comment\x00hello") + chunk(b"iCCP", b"junk\x00\x00" + b"\x01\x02\x03")
    np.testing.assert_array_equal(decode_image(png(GRAY8, extra=text), "a.png"), GRAY8)
    assert capfd.readouterr().err == ""
    bad = bytearray(png(GRAY8, extra=text))
    bad[bad.index(b"iCCP") + 5] ^= 1
    with pytest.raises(InputError, match="CRC error in chunk iCCP"):
        image_header(bytes(bad), "a.png")


HOSTILE_WORDS = {
    "bomb-20000x20000.bmp": "larger than the limit",
    "bomb-8192x8192-truncated.bmp": "truncated BMP",
    "huge-ihdr-100000x100000.png": "larger than the limit",
    "zero-width.png": "0x37",
    "zero-height.bmp": "53x0",
    "empty.png": "empty image file",
    "text.png": "text file",
    "truncated.png": "truncated",
    "truncated.bmp": "truncated BMP",
    "truncated.jpg": "truncated JPEG",
    "bad-crc.png": "CRC error in chunk IDAT",
    "corrupt-zlib-valid-crc.png": "compressed image data",
    "short-idat-valid-crc.png": "header announces",
    "bad-filter-byte.png": "filter type",
    "bit-depth-1.png": "bit depth 1",
    "corrupt-entropy.jpg": "corrupt JPEG data (Corrupt JPEG data",
    "truncated.tif": "truncated TIFF",
    "gif-named.png": "accepted",
}


def test_each_hostile_sample_gives_exactly_one_input_error_and_nothing_on_stderr(tmp_path):
    samples = hostile_samples()
    assert set(samples) == set(HOSTILE_WORDS)
    for name, data in samples.items():
        (tmp_path / name).write_bytes(data)
    (tmp_path / "good.png").write_bytes(png(RGB16))
    (tmp_path / "good.jpg").write_bytes(pil(Image.fromarray(RGB8), "JPEG"))
    code = """
        import json, sys
        from pathlib import Path
        from boresight.errors import InputError
        from boresight.formats.images import decode_image, image_header
        out = {}
        for p in sorted(Path(sys.argv[1]).iterdir()):
            data = p.read_bytes()
            errors = []
            for call in (lambda: image_header(data, p), lambda: decode_image(data, p)):
                try:
                    r = call()
                    errors.append("ok " + str(getattr(r, "shape", "")))
                except InputError as e:
                    errors.append("InputError " + str(e))
            out[p.name] = errors
        print(json.dumps(out))
    """
    r = subprocess.run([sys.executable, "-c", textwrap.dedent(code), str(tmp_path)], capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 0, r.stderr
    assert r.stderr == ""
    out = json.loads(r.stdout)
    assert out["good.png"] == ["ok ", "ok (37, 53, 3)"] and out["good.jpg"] == ["ok ", "ok (37, 53, 3)"]
    for name, words in HOSTILE_WORDS.items():
        header_result, decode_result = out[name]
        assert decode_result.startswith("InputError ") and words in decode_result, (name, decode_result)
        assert "\n" not in decode_result and str(tmp_path / name) in decode_result
        if name not in ("corrupt-entropy.jpg", "corrupt-zlib-valid-crc.png", "short-idat-valid-crc.png",
                        "bad-filter-byte.png"):  # those need the pixel data to be found out
            assert header_result == decode_result, name


def test_without_these_checks_the_libraries_do_write_to_stderr(tmp_path):
    """Control: the raw decoder prints on the same samples, so the silence above is this module's doing."""
    samples = hostile_samples()
    code = """
        import sys, cv2, numpy as np
        cv2.imdecode(np.frombuffer(open(sys.argv[1], "rb").read(), np.uint8), cv2.IMREAD_UNCHANGED)
    """
    said = []
    for name in ("corrupt-entropy.jpg", "corrupt-zlib-valid-crc.png", "truncated.png"):
        (tmp_path / name).write_bytes(samples[name])
        r = subprocess.run([sys.executable, "-c", textwrap.dedent(code), str(tmp_path / name)], capture_output=True,
                           text=True, timeout=60)
        said.append(r.stderr.strip())
    if not any(said):
        pytest.skip("this OpenCV build prints nothing for these samples")
    assert "Corrupt JPEG data" in said[0] or "libpng" in said[1] or "PNG" in said[2]


def test_bomb_is_refused_without_allocating():
    data = (BAD / "image-bomb-20000x20000.bmp").read_bytes()
    tracemalloc.start()
    try:
        with pytest.raises(InputError):
            decode_image(data, "bomb.bmp")
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert peak < 1_000_000  # the decoded image would be 1.2 GB


def test_bomb_under_an_address_space_limit():
    """In a subprocess limited to its current address space + 150 MB: allocating the declared image
    fails there (the limit bites), yet both bombs give an InputError, no MemoryError."""
    code = """
        import resource, sys
        import cv2  # mapped before the limit is set
        import numpy as np
        from boresight.errors import InputError
        from boresight.formats.images import decode_image
        vm = next(int(l.split()[1]) for l in open("/proc/self/status") if l.startswith("VmSize:")) * 1024
        resource.setrlimit(resource.RLIMIT_AS, (vm + 150_000_000, resource.RLIM_INFINITY))
        try:
            np.ones(8192 * 8192 * 3, np.uint8)
            print("allocated")
        except MemoryError:
            print("limit works")
        for p in sys.argv[1:]:
            try:
                decode_image(open(p, "rb").read(), p)
            except InputError as e:
                print("InputError", e)
    """
    files = [BAD / "image-bomb-20000x20000.bmp", BAD / "image-bomb-8192x8192-truncated.bmp"]
    if not Path("/proc/self/status").exists():
        pytest.skip("needs Linux /proc")
    r = subprocess.run([sys.executable, "-c", textwrap.dedent(code), *map(str, files)], capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 0 and r.stderr == "", r.stderr
    lines = r.stdout.splitlines()
    assert lines[0] == "limit works"
    assert len(lines) == 3 and all(ln.startswith("InputError") for ln in lines[1:])


def test_pixel_limit_and_expected_size():
    assert MAX_IMAGE_PIXELS == 8192 * 8192
    # an 8192 x 8192 zero image deflates to ~65 kB: accepted by size alone, refused against the intrinsics
    ihdr = struct.pack(">IIBBBBB", 8192, 8192, 8, 0, 0, 0, 0)
    comp = zlib.compressobj()
    idat = b"".join(comp.compress(b"\x00" * 8193 * 512) for _ in range(16)) + comp.flush()
    big = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", idat) + chunk(b"IEND", b"")
    assert len(big) < 200_000 and image_header(big, "b.png").width == 8192
    tracemalloc.start()
    try:
        with pytest.raises(InputError, match="image is 8192x8192 px, expected 1280x960"):
            decode_image(big, "b.png", expected_size=(1280, 960))
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert peak < 1_000_000
    ihdr = struct.pack(">IIBBBBB", 8193, 8192, 8, 0, 0, 0, 0)
    with pytest.raises(InputError, match="larger than the limit"):
        image_header(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", idat) + chunk(b"IEND", b""), "c")


@pytest.mark.parametrize("fmt", ["png", "bmp", "jpeg", "tiff", "ppm", "png16-interlaced"])
def test_every_truncation_is_one_input_error(fmt, capfd):
    data = {"png": lambda: pil(Image.fromarray(RGB8), "PNG"), "bmp": lambda: pil(Image.fromarray(RGB8), "BMP"),
            "jpeg": lambda: pil(Image.fromarray(RGB8), "JPEG"), "tiff": lambda: pil(Image.fromarray(RGB8), "TIFF"),
            "ppm": lambda: pil(Image.fromarray(RGB8), "PPM"),
            "png16-interlaced": lambda: png(RGB16, interlace=True)}[fmt]()
    assert decode_image(data, "whole").shape == (37, 53, 3)
    cuts = sorted(set(range(0, len(data), max(1, len(data) // 150))) | set(range(len(data) - 12, len(data))))
    for n in cuts:
        with pytest.raises(InputError) as e:
            decode_image(data[:n], "cut")
        assert str(e.value).startswith("cut: "), (n, str(e.value))
    assert capfd.readouterr().err == ""


def test_random_byte_flips_never_escape(capfd):
    """Any damaged PNG/BMP: decoded at the right size (a pixel changed) or one InputError, silently."""
    rng = np.random.default_rng(4)
    for data in (png(RGB8), pil(Image.fromarray(RGB8), "BMP"), png(GRAY16, interlace=True)):
        for _ in range(150):
            b = bytearray(data)
            for k in rng.integers(0, len(b), rng.integers(1, 4)):
                b[k] = int(rng.integers(0, 256))
            try:
                img = decode_image(bytes(b), "flip", expected_size=(53, 37))
                assert img.shape[:2] == (37, 53)
            except InputError as e:
                assert "\n" not in str(e)
    assert capfd.readouterr().err == ""
