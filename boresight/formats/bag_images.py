"""Camera frames of a ROS bag (``boresight import-rosbag``): per acquisition window the frame nearest the
window's middle, decoded to OpenCV's order; every frame's size checked against the camera's intrinsics
from its header before anything is decoded.

``sensor_msgs/msg/Image`` (mono8, mono16, bgr8, rgb8; rgb8 converted to BGR) or ``CompressedImage``
(PNG, or JPEG with a warning: lossy compression moves the target centre). A CompressedImage's size is
read from its PNG/JPEG header (:func:`boresight.formats.images.image_header`), so a frame announcing
20000 x 20000 px is refused without allocating its pixels. A window without a frame of a camera is left
empty for that camera (the camera did not see the target then); a camera without a frame in any window is
an ``InputError``.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError, quoted

__all__ = ["ENCODINGS", "decode_frame", "frame_size", "select_frames"]

#: Image encodings read: numpy dtype and channels
ENCODINGS = {"mono8": (np.uint8, 1), "8UC1": (np.uint8, 1), "mono16": (np.uint16, 1), "16UC1": (np.uint16, 1),
             "bgr8": (np.uint8, 3), "rgb8": (np.uint8, 3)}


def _iso(t_ns, unit="ms"):
    return str(np.datetime_as_string(np.asarray(t_ns, dtype=np.int64).astype("datetime64[ns]"), unit=unit))


def _where(bag, topic, stamp):
    return f"{bag} {topic} frame at {_iso(stamp)} UTC"


def frame_size(msgtype, m, bag, topic, stamp, field):
    """(width, height) px a frame announces (an Image's fields, a CompressedImage's PNG/JPEG header),
    without decoding it; ``InputError`` for a header that is not PNG/JPEG or exceeds the size limits."""
    from .images import image_header
    if msgtype.endswith("CompressedImage"):
        data = np.asarray(m.data, dtype=np.uint8).tobytes()
        magic = data[:8]
        if magic != b"\x89PNG\r\n\x1a\n" and magic[:2] != b"\xff\xd8":
            raise InputError(f"CompressedImage format {quoted(m.format)}: not a PNG or JPEG", file=bag, field=field)
        h = image_header(data, _where(bag, topic, stamp))
        return h.width, h.height
    return int(m.width), int(m.height)


def decode_frame(msgtype, m, field, bag, stamp=0, topic=""):
    """An Image / CompressedImage message -> (pixels in OpenCV order, warning or None)."""
    if msgtype.endswith("CompressedImage"):
        from .images import decode_image
        data = np.asarray(m.data, dtype=np.uint8).tobytes()
        kind = "png" if data[:8] == b"\x89PNG\r\n\x1a\n" else "jpeg" if data[:2] == b"\xff\xd8" else None
        if kind is None:
            raise InputError(f"CompressedImage format {quoted(m.format)}: not a decodable PNG or JPEG (grey or BGR)",
                             file=bag, field=field)
        img = decode_image(data, _where(bag, topic, stamp) if stamp else f"{bag} {field}")
        note = (f"{field}: JPEG frames: lossy compression moves the target centre (record raw or PNG-compressed "
                "images)") if kind == "jpeg" else None
        return img, note
    if m.encoding not in ENCODINGS:
        raise InputError(f"image encoding {quoted(m.encoding)} is not one of {', '.join(ENCODINGS)}",
                         file=bag, field=field)
    dtype, ch = ENCODINGS[m.encoding]
    h, w, step = int(m.height), int(m.width), int(m.step)
    row = w * ch * np.dtype(dtype).itemsize
    buf = np.asarray(m.data, dtype=np.uint8)
    if h == 0 or w == 0 or step < row or buf.size < step * h:
        raise InputError(f"image {w}x{h} {m.encoding} with step {step} holds {buf.size} bytes: inconsistent",
                         file=bag, field=field)
    pix = np.ascontiguousarray(buf[:step * h].reshape(h, step)[:, :row])
    pix = pix.view(np.dtype(dtype).newbyteorder(">" if m.is_bigendian else "<")).astype(dtype)
    pix = pix.reshape((h, w, 3) if ch == 3 else (h, w))
    if m.encoding == "rgb8":
        pix = pix[..., ::-1]
    return np.ascontiguousarray(pix), None


def select_frames(messages, windows, bag, topic, field, size=None, intrinsics_file=None):
    """Per window, the frame whose stamp is nearest the window's middle.

    ``messages``: iterable of (msgtype, stamp_ns, message); ``size``: (width, height) every frame must
    have (the intrinsics'), checked on every frame from its header. Returns ``(frames, notes)``:
    ``frames[k]`` is ``(stamp, pixels)`` or ``None`` when window ``k`` holds no frame; ``InputError``
    when no window holds one."""
    starts = np.array([w["start_ns"] for w in windows], dtype=np.int64)
    ends = np.array([w["end_ns"] for w in windows], dtype=np.int64)
    mids = starts + (ends - starts) // 2
    best = [None] * len(windows)
    n_frames = 0
    for msgtype, stamp, m in messages:
        n_frames += 1
        if size is not None:
            got = frame_size(msgtype, m, bag, topic, stamp, field)
            if tuple(got) != tuple(size):
                raise InputError(f"the frame on {quoted(topic)} at {_iso(stamp)} UTC is {got[0]}x{got[1]} px but the "
                                 f"intrinsics are for {size[0]}x{size[1]}", file=intrinsics_file or bag, field=field)
        for k in np.flatnonzero((starts <= stamp) & (stamp <= ends)):
            if best[k] is None or abs(stamp - mids[k]) < best[k][0]:
                best[k] = (abs(stamp - mids[k]), stamp, msgtype, m)
    if all(b is None for b in best):
        raise InputError(f"no frame on {quoted(topic)} in any of the {len(windows)} windows ({n_frames} frames on the "
                         "topic)", file=bag, field=field)
    frames, notes = [], set()
    for b in best:
        if b is None:
            frames.append(None)
            continue
        pix, note = decode_frame(b[2], b[3], field, bag, b[1], topic)
        frames.append((b[1], pix))
        notes.add(note)
    missing = [w["id"] for w, f in zip(windows, frames) if f is None]
    if missing:
        shown = ", ".join(missing[:8]) + (", ..." if len(missing) > 8 else "")
        notes.add(f"{field}: no frame on {quoted(topic)} in {len(missing)} of {len(windows)} windows ({shown}): left "
                  "empty (not seen)")
    return frames, sorted(n for n in notes if n)
