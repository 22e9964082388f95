"""Target identification: which pixel of each image is the target (paper section 2: "image analysis allows
target centre pixel to be identified in each image").

First look: in every image the target is searched for near the pixel predicted by the nominal mounting
(``nominal_ypr_deg``, wide: :data:`NOMINAL_SIGMA_DEG`), with the target's expected radius from the range
once one target is found. Second look: where the first left the target ambiguous or not found, it is
searched for again near the pixel predicted by a first solve (a few pixels instead of degrees). Pixels
picked by hand in ``pixels.csv`` take the place of the extraction. Every image's decoded pixels are used
once and then dropped; a crop around each detection is kept for the report's thumbnails.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import hashlib
import os

import numpy as np
import pandas as pd

from ..geometry.attitude import M321
from ..geometry.camera import cam_to_pixel
from ..errors import InputError
from ..formats.images import MAX_IMAGE_FILE_BYTES, decode_image
from ..formats.textfile import read_regular_file
from ..image.target import Detection, detect_target
from .observations import line_of_sight_body
from .reasons import reason, text

__all__ = ["NOMINAL_SIGMA_DEG", "CameraGeometry", "Identification", "POINT_COLUMNS", "identify_targets"]

#: 1-sigma of the drawing's nominal mounting used to predict where the target should appear (deg).
NOMINAL_SIGMA_DEG = 3.0
#: the columns of a camera's points table
POINT_COLUMNS = ("acquisition", "image", "pixel_source", "u_px", "v_px", "confidence", "r_body", "range_m",
                 "used", "reasons", "reason")


@dataclass(frozen=True)
class CameraGeometry:
    """Where one camera is: its id, intrinsics, surveyed ECEF position and covariance, and the geodetic
    latitude/longitude of that position (the origin of its NED frame), with its nominal mounting and the
    mean parked attitude (``M_ecef_body``)."""

    camera_id: str
    intrinsics: object
    camera_ecef_m: np.ndarray
    camera_cov_ecef_m2: np.ndarray
    lat_rad: float
    lon_rad: float
    M_nominal: np.ndarray
    M_ecef_body: np.ndarray


@dataclass(frozen=True)
class Identification:
    """The points table of one camera (:data:`POINT_COLUMNS`: one row per acquisition listing an image
    of it or a picked pixel) and, per extracted image, ``(Detection, crop, (u0, v0))``: the detection and
    a crop of the image around it whose top-left pixel is (u0, v0) in the image."""

    points: pd.DataFrame
    detections: dict = field(default_factory=dict)


def _crop(image: np.ndarray, det: Detection):
    h, w = image.shape[:2]
    found = np.isfinite(det.u_px) and np.isfinite(det.v_px)
    uc, vc = (det.u_px, det.v_px) if found else ((w - 1) / 2, (h - 1) / 2)
    half = int(max(40, 4 * (det.radius_px if np.isfinite(det.radius_px) else 0) + 8))
    u0, v0 = max(0, int(round(uc)) - half), max(0, int(round(vc)) - half)
    return np.array(image[v0:int(round(vc)) + half + 1, u0:int(round(uc)) + half + 1]), (u0, v0)


class _Identifier:
    """The rows of one camera's points table while its targets are looked for."""

    def __init__(self, session, acq: pd.DataFrame, geo: CameraGeometry, progress):
        self.session, self.geo, self.progress = session, geo, progress
        self.quality = session.quality
        self.rows, self.detections, self.images, self.px_m = [], {}, {}, None
        images = session.acquisitions.set_index("id")[geo.camera_id]
        picked = {}
        if session.pixels is not None and len(session.pixels):
            sel = session.pixels[session.pixels["camera"] == geo.camera_id]
            picked = {r.acquisition: (r.u_px, r.v_px) for r in sel.itertuples(index=False)}
        for a in acq.itertuples(index=False):
            image = str(images.get(a.id, "") or "")
            if image or a.id in picked:
                self.rows.append(self._row(a, image, picked.get(a.id)))

    def _row(self, a, image, picked) -> dict:
        g = self.geo
        row = {"acquisition": a.id, "image": image, "window_ok": bool(a.used), "window_reasons": a.reasons,
               "pixel_source": None, "u_px": np.nan, "v_px": np.nan, "confidence": np.nan, "detection": ()}
        target = np.array([a.target_x_m, a.target_y_m, a.target_z_m])
        ypr = np.radians([a.heading_true_deg, a.pitch_deg, a.roll_deg])
        if np.all(np.isfinite(target)):
            row["r_body"] = line_of_sight_body(target[None], g.camera_ecef_m, ypr[None], g.lat_rad, g.lon_rad)[0]
            row["range_m"] = float(np.linalg.norm(target - g.camera_ecef_m))
        else:
            row["r_body"], row["range_m"] = np.full(3, np.nan), np.nan
        if picked is not None:
            row["u_px"], row["v_px"] = picked
            row["pixel_source"], row["confidence"] = "picked", 1.0
        return row

    def read(self, rel: str) -> np.ndarray:
        """The pixels of one image: its bytes read once, checked against the SHA-256 the session recorded when
        it was loaded (so the provenance is of the pixels used), decoded after a header check."""
        path = self.session.root / os.path.normpath(rel)     # as the loader resolved it (a/../b = b)
        data = read_regular_file(path, max_bytes=MAX_IMAGE_FILE_BYTES, what="image")
        key = path.relative_to(self.session.root).as_posix()
        if hashlib.sha256(data).hexdigest() != self.session.files.get(key):
            raise InputError("the image changed since the session was loaded", file=path)
        intr = self.geo.intrinsics
        return decode_image(data, path, expected_size=(intr.width, intr.height))

    def detect(self, row: dict, image: np.ndarray, M: np.ndarray, sigma_px: float) -> None:
        """Extract the target near the pixel predicted by mounting ``M``; fill the row's pixel fields."""
        intr = self.geo.intrinsics
        pred = cam_to_pixel(M @ row["r_body"], intr) if np.all(np.isfinite(row["r_body"])) else None
        if pred is not None and not np.all(np.isfinite(pred)):
            pred = None
        expected = self.px_m / row["range_m"] if self.px_m and np.isfinite(row["range_m"]) else None
        det = detect_target(image, predicted_uv=pred, predicted_sigma_px=sigma_px, expected_radius_px=expected)
        if det.ok and not self.px_m and np.isfinite(row["range_m"]):
            self.px_m = det.radius_px * row["range_m"]   # the target's apparent radius x range (px m)
        crop, origin = _crop(image, det)
        self.detections[row["acquisition"]] = (det, crop, origin)
        row["pixel_source"], row["confidence"] = "extracted", det.confidence
        row["u_px"], row["v_px"] = det.u_px, det.v_px
        row["detection"] = ()
        if not det.ok:
            code = "ambiguous" if det.ambiguous else "not_found"
            row["detection"] = (reason(code, detail=det.reason, predicted=pred is not None),)
        elif det.confidence < self.quality.min_detection_confidence:
            row["detection"] = (reason("low_confidence", value=det.confidence,
                                       limit=self.quality.min_detection_confidence),)

    def first_look(self) -> None:
        g = self.geo
        sigma_px = float(g.intrinsics.K[0, 0] * np.radians(NOMINAL_SIGMA_DEG))
        for row in self.rows:
            if row["pixel_source"] != "picked":
                image = self.read(row["image"])
                self.detect(row, image, g.M_nominal, sigma_px)
                if self.needs_second_look(row):
                    self.images[row["acquisition"]] = image   # kept only while a second look may need it
            self.progress.update(1)

    def needs_second_look(self, row) -> bool:
        return bool(row["detection"]) and row["window_ok"] and bool(np.all(np.isfinite(row["r_body"])))

    def second_look(self, M: np.ndarray, rms_deg: float) -> None:
        sigma_px = float(self.geo.intrinsics.K[0, 0] * np.radians(max(2.0 * rms_deg, 0.1)))
        for row in self.rows:
            if row["acquisition"] in self.images and self.needs_second_look(row):
                self.detect(row, self.images[row["acquisition"]], M, sigma_px)

    def table(self) -> pd.DataFrame:
        out = []
        for r in self.rows:
            reasons = tuple(r["window_reasons"]) + tuple(r["detection"])
            out.append({**{k: r[k] for k in POINT_COLUMNS[:8]}, "used": r["window_ok"] and not r["detection"],
                        "reasons": reasons, "reason": text(reasons)})
        return pd.DataFrame(out, columns=list(POINT_COLUMNS))


def identify_targets(session, acq: pd.DataFrame, geo: CameraGeometry, *,
                     first_solve: Callable[[pd.DataFrame], tuple[np.ndarray, float] | None],
                     progress) -> Identification:
    """Find the target in every image of one camera (see the module docstring). ``first_solve(points)``
    returns ``(M_cam_body, rms_deg)`` of a first alignment of the points table, or ``None`` if that cannot
    be trusted; it is called only when some images need a second look."""
    ident = _Identifier(session, acq, geo, progress)
    ident.first_look()
    points = ident.table()
    retry = [r for r in ident.rows if ident.needs_second_look(r)]
    if retry and not points.empty and int(points["used"].sum()) >= session.quality.min_points:
        first = first_solve(points)
        if first is not None:
            ident.second_look(*first)
            points = ident.table()
    ident.images.clear()
    return Identification(points, dict(ident.detections))


def nominal_matrix(ypr_deg) -> np.ndarray:
    """``M321`` of a nominal mounting given in degrees."""
    return M321(*np.radians(ypr_deg))
