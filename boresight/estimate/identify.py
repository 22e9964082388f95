"""Target identification across the session: which pixel of each image is the target (paper section 2:
"image analysis allows target centre pixel to be identified in each image").

1. Every image gives its few target-like candidates, at every scale (``boresight.image.candidates``), each
   rejected one with its reason; with ``[target] diameter_m`` stated, at the disc size it gives at the
   window's RTK range (0.6-1.7 x), and again at every scale, with a warning, when that size is not confirmed
   (:func:`_size_disagrees`). Without it, the diameter measured in a camera identified before (the same
   target, :attr:`Identification.measured_diameter_m`) sizes the search in the same way, and a size the
   images do not confirm is searched again at every scale without a warning (the user stated none).
   Candidates that stay at the same pixel while the target moves between acquisitions are background (a
   lamp, a hot exhaust), whatever their strength.
2. Per camera, the assignment one rotation explains (:func:`boresight.estimate.consensus.consensus`), the
   stated ``nominal_ypr_deg`` a prior of width ``nominal_sigma_deg``, not a gate; without a nominal, by
   consensus alone (with a warning: the plausibility check is off). Two assignments that explain the data
   about equally well are ambiguous: the camera is refused with both hypotheses, never guessed.
3. An image whose candidates the rotation does not explain gets a second look at the pixel the rotation
   predicts (a weak target the first pass ranked below a distractor).

Pixels picked by hand in ``pixels.csv`` take the place of the extraction. Every image is decoded from the
bytes whose SHA-256 the session recorded when it was loaded (so the provenance is of the pixels used); a
crop around each candidate is kept for the report's thumbnails.
"""

from __future__ import annotations

import hashlib
import os
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from ..errors import FileChangedError, SolveError
from ..formats.images import MAX_IMAGE_FILE_BYTES, DamagedImage, decode_image
from ..formats.textfile import read_regular_file
from ..geometry.attitude import M321
from ..geometry.camera import cam_to_pixel, outside_frame_px, pixel_to_cam
from ..image.candidates import find_candidates
from ..image.target import Detection, detect_target
from ..progress import NullProgress
from .cache import SolveCache, candidates_key
from .consensus import consensus, static_candidates
from .observations import line_of_sight_body
from .reasons import damaged_image, reason, text

__all__ = ["NOMINAL_SIGMA_DEG", "MAX_CANDIDATES", "CameraGeometry", "Identification", "POINT_COLUMNS",
           "outside_frame_px", "identify_targets", "nominal_matrix"]

#: the verdict of a candidate the consensus found to be static background; a second look never takes a
#: detection within STATIC_TOL_PX of one (the tolerance of :func:`~boresight.estimate.consensus.static_candidates`)
STATIC_VERDICT = "static background"
STATIC_TOL_PX = 2.0

#: default 1-sigma of the drawing's nominal mounting (deg), ``[[cameras]] nominal_sigma_deg``
NOMINAL_SIGMA_DEG = 3.0
#: candidates kept per image
MAX_CANDIDATES = 5
#: the inlier gate: this many of a point's modelled angular sigmas, and at least _MIN_GATE_DEG
_GATE_SIGMAS, _MIN_GATE_DEG = 5.0, 0.3
#: the columns of a camera's points table
POINT_COLUMNS = ("acquisition", "image", "pixel_source", "u_px", "v_px", "confidence", "r_body", "range_m",
                 "used", "reasons", "reason")


@dataclass(frozen=True)
class CameraGeometry:
    """Where one camera is: its id, intrinsics, surveyed ECEF position and covariance, and the geodetic
    latitude/longitude of that position (the origin of its NED frame), with its nominal mounting (or None)
    and the mean parked attitude (``M_ecef_body``)."""

    camera_id: str
    intrinsics: object
    camera_ecef_m: np.ndarray
    camera_cov_ecef_m2: np.ndarray
    lat_rad: float
    lon_rad: float
    M_nominal: np.ndarray | None
    M_ecef_body: np.ndarray
    nominal_sigma_deg: float = NOMINAL_SIGMA_DEG


@dataclass(frozen=True)
class Identification:
    """The points table of one camera (:data:`POINT_COLUMNS`: one row per acquisition listing an image of it
    or a picked pixel); per extracted image ``(Detection, crop, (u0, v0))`` (the chosen target, a crop around
    it whose top-left pixel is (u0, v0)); per image every candidate with its verdict (``candidates``:
    {acquisition: [(Candidate, verdict)]}, verdict "chosen" or why not); ``warnings``; ``consensus``: the
    best and runner-up hypotheses (or None); ``measured_diameter_m``: the target's diameter (m) measured on
    the chosen discs (median radius x RTK range), None unless an unambiguous consensus chose the target in
    at least half of the images."""

    points: pd.DataFrame
    detections: dict = field(default_factory=dict)
    candidates: dict = field(default_factory=dict)
    warnings: tuple[str, ...] = ()
    consensus: object = None
    measured_diameter_m: float | None = None


def nominal_matrix(ypr_deg) -> np.ndarray | None:
    """``M321`` of a nominal mounting given in degrees (None when none is stated)."""
    return None if ypr_deg is None else M321(*np.radians(ypr_deg))


def _crop(image: np.ndarray, u: float, v: float, radius_px: float):
    h, w = image.shape[:2]
    found = np.isfinite(u) and np.isfinite(v)
    uc, vc = (u, v) if found else ((w - 1) / 2, (h - 1) / 2)
    half = int(max(40, 4 * (radius_px if np.isfinite(radius_px) else 0) + 8))
    u0, v0 = max(0, int(round(uc)) - half), max(0, int(round(vc)) - half)
    return np.array(image[v0:int(round(vc)) + half + 1, u0:int(round(uc)) + half + 1]), (u0, v0)


class _Identifier:
    """The rows of one camera's points table while its targets are looked for."""

    def __init__(self, session, acq: pd.DataFrame, geo: CameraGeometry, progress, diameter_m: float | None = None):
        self.session, self.geo, self.progress = session, geo, progress
        self.diameter_m = diameter_m    # the target diameter (m) the first pass searches for (None: every size)
        self.quality = session.quality
        self.rows, self.detections, self.candidates, self.sets, self.crops = [], {}, {}, {}, {}
        self.px_m, self.result = None, None     # set by the consensus (_apply)
        images = session.acquisitions.set_index("id")[geo.camera_id]
        picked = {}
        if session.pixels is not None and len(session.pixels):
            sel = session.pixels[session.pixels["camera"] == geo.camera_id]
            picked = {r.acquisition: (r.u_px, r.v_px) for r in sel.itertuples(index=False)}
        self.acq = acq.set_index("id")
        for a in acq.itertuples(index=False):
            image = str(images.get(a.id, "") or "")
            if image or a.id in picked:
                self.rows.append(self._row(a, image, picked.get(a.id)))

    def _row(self, a, image, picked) -> dict:
        g = self.geo
        row = {"acquisition": a.id, "image": image, "window_ok": bool(a.used), "window_reasons": a.reasons,
               "pixel_source": None, "u_px": np.nan, "v_px": np.nan, "confidence": np.nan, "detection": (),
               "damaged": damaged_image(self.session.damaged_images, os.path.normpath(image) if image else "")}
        target = np.array([a.target_x_m, a.target_y_m, a.target_z_m])
        ypr = np.radians([a.heading_true_deg, a.pitch_deg, a.roll_deg])
        if np.all(np.isfinite(target)):
            row["r_body"] = line_of_sight_body(target[None], g.camera_ecef_m, ypr[None], g.lat_rad, g.lon_rad)[0]
            row["range_m"] = float(np.linalg.norm(target - g.camera_ecef_m))
            row["sigma_rad"] = self._point_sigma(np.asarray(a.target_cov_ecef_m2), row["range_m"])
        else:
            row["r_body"], row["range_m"], row["sigma_rad"] = np.full(3, np.nan), np.nan, np.nan
        if picked is not None:
            row["u_px"], row["v_px"] = picked
            row["pixel_source"], row["confidence"] = "picked", 1.0
        return row

    def _point_sigma(self, cov, range_m) -> float:
        """A point's modelled angular 1-sigma (rad): its target's RTK sigma over the range and the pixel's."""
        s_t = np.sqrt(np.trace(cov) / 3) if np.all(np.isfinite(cov)) else np.nan
        pixel = float(self.session.errors.pixel_sigma_px) / float(self.geo.intrinsics.K[0, 0])
        return float(np.hypot(s_t / range_m, pixel))

    def read(self, rel: str) -> np.ndarray:
        """The pixels of one image, decoded (after a header check) from the bytes the loader read and hashed
        (``Session.image_bytes``: the provenance is of the pixels used). The bytes are handed over once (taken
        out of ``image_bytes``) and the pixels are not kept, so a solve never holds every image at once (peak
        memory, tests/test_hostile.py); a second look at an image, or a session without its bytes, reads the
        file again and checks it against the SHA-256 the loader recorded."""
        path = self.session.root / os.path.normpath(rel)     # as the loader resolved it (a/../b = b)
        key = path.relative_to(self.session.root).as_posix()
        data = self.session.image_bytes.pop(key, None)
        if data is None:
            data = read_regular_file(path, max_bytes=MAX_IMAGE_FILE_BYTES, what="image")
            if hashlib.sha256(data).hexdigest() != self.session.files.get(key):
                raise FileChangedError("the image changed since the session was loaded", file=path)
        intr = self.geo.intrinsics
        # the loader's image_header accepted these bytes (the same SHA-256): their PNG CRCs are not summed again
        return decode_image(data, path, expected_size=(intr.width, intr.height), header_checked=True)

    # ----------------------------------------------------------------------------------- the three steps

    def expected_radius_px(self, row) -> float | None:
        """The target disc's radius (px) at this row's RTK range from the searched ``diameter_m`` (None
        without one or when the range is unknown)."""
        d_m = self.diameter_m
        if not d_m or not np.isfinite(row["range_m"]) or row["range_m"] <= 0:
            return None
        return float(self.geo.intrinsics.K[0, 0]) * 0.5 * d_m / row["range_m"]

    def candidates_pass(self, store=None) -> None:
        """Every extracted image's candidates and their crops, each search for discs of the size ``diameter_m``
        gives at the row's range (0.6-1.7 x; every size without it); ``store``: the ``candidates`` store of a
        :class:`~boresight.estimate.cache.SolveCache` (looked in first, filled; None: not cached)."""
        for row in self.rows:
            if row["pixel_source"] != "picked" and not row["damaged"]:
                self._search(row, store)
            self.progress.update(1)

    def _search(self, row, store) -> None:
        """One image's candidates and crops; an image found damaged only when decoded rejects its point."""
        expected = self.expected_radius_px(row)
        key = None
        if store is not None:
            rel = (self.session.root / os.path.normpath(row["image"])).relative_to(self.session.root)
            key = candidates_key(self.geo.camera_id, self.session.files.get(rel.as_posix()), self.geo.intrinsics,
                                 expected)
        hit = store.get(key) if key is not None else None
        if hit is None:
            try:
                image = self.read(row["image"])
            except DamagedImage as err:
                row["damaged"] = damaged_image({row["image"]: err.message}, row["image"])
                return
            cs = find_candidates(image, max_candidates=MAX_CANDIDATES, expected_radius_px=expected)
            hit = (cs, [_crop(image, c.u_px, c.v_px, c.radius_px) for c in cs.plausible])
            if key is not None:
                store[key] = hit
        self.sets[row["acquisition"]], self.crops[row["acquisition"]] = hit

    def _arrays(self):
        rows = [r for r in self.rows if r["acquisition"] in self.sets]
        k = max([len(self.sets[r["acquisition"]].plausible) for r in rows] + [1])
        uv = np.full((len(rows), k, 2), np.nan)
        for i, r in enumerate(rows):
            for c, cand in enumerate(self.sets[r["acquisition"]].plausible):
                uv[i, c] = cand.u_px, cand.v_px
        valid = np.all(np.isfinite(uv), -1)
        b = np.zeros((len(rows), k, 3))
        if valid.any():
            b[valid] = pixel_to_cam(uv[valid], self.geo.intrinsics)
        return rows, uv, valid, b

    def identify(self):
        """The consensus over the candidates; returns (result or None, rows, uv, static)."""
        rows, uv, valid, b = self._arrays()
        if not rows:
            return None, rows, uv, valid
        r = np.array([row["r_body"] for row in rows])
        voter = np.array([row["window_ok"] and np.all(np.isfinite(row["r_body"])) for row in rows])
        static = static_candidates(uv, valid & voter[:, None], np.where(np.isfinite(r), r, 0.0))
        gate = np.array([max(_GATE_SIGMAS * row["sigma_rad"], np.radians(_MIN_GATE_DEG))
                         if np.isfinite(row["sigma_rad"]) else np.inf for row in rows])
        usable = valid & ~static
        if voter.sum() < 3:
            return None, rows, uv, static
        g = self.geo
        result = consensus(b[voter], usable[voter], r[voter], gate[voter], M_nominal=g.M_nominal,
                           nominal_sigma=np.radians(g.nominal_sigma_deg))
        if result.best is None:
            return None, rows, uv, static
        # every image, voting or not, takes the candidate the best rotation predicts, within its own gate
        p = r @ result.best.M_cam_body.T
        d = np.arccos(np.clip(np.einsum("ni,nki->nk", np.nan_to_num(p), b), -1, 1))
        d = np.where(usable, d, np.inf)
        self._apply(rows, d, gate, static, result)
        return result, rows, uv, static

    def _apply(self, rows, d, gate, static, result) -> None:
        px_m = []
        for i, row in enumerate(rows):
            a = row["acquisition"]
            cs = self.sets[a]
            best = int(np.argmin(d[i])) if d.shape[1] else -1
            chosen = best if best >= 0 and d[i, best] < gate[i] else -1
            verdicts = []
            for c, cand in enumerate(cs.plausible):
                if c == chosen:
                    verdicts.append((cand, "chosen"))
                elif static[i, c]:
                    verdicts.append((cand, STATIC_VERDICT + ": at the same pixel in several images while the "
                                           "target moved"))
                else:
                    off = np.degrees(d[i, c]) if np.isfinite(d[i, c]) else float("nan")
                    verdicts.append((cand, f"not explained by the session's rotation ({off:.2f} deg from the "
                                           "predicted direction)"))
            verdicts += [(cand, cand.reason) for cand in cs.rejected]
            self.candidates[a] = verdicts
            if chosen >= 0:
                cand = cs.plausible[chosen]
                self._set(row, cand.u_px, cand.v_px, min(1.0, cand.snr / 10.0), cand.radius_px, cand.contrast,
                          cand.snr, len(cs.plausible), self.crops[a][chosen], ())
                if np.isfinite(row["range_m"]):
                    px_m.append(cand.radius_px * row["range_m"])
            else:
                nearest = np.degrees(d[i].min()) if np.isfinite(d[i]).any() else None
                detail = (f"no candidate within {np.degrees(gate[i]):.2f} deg of the direction the session's rotation "
                          "predicts" + (f" (nearest {nearest:.2f} deg)" if nearest is not None else ""))
                why = reason("not_identified", detail=detail)
                if not cs.plausible:
                    why = reason("not_found", detail="no blob found" + (f" ({cs.reason})" if cs.reason else ""),
                                 predicted=False)
                self._set(row, np.nan, np.nan, 0.0, np.nan, np.nan, np.nan, len(cs.plausible),
                          (np.zeros((1, 1), np.uint8), (0, 0)), (why,))
        self.px_m = float(np.median(px_m)) if px_m else None
        self.result = result

    def _set(self, row, u, v, conf, radius, contrast, snr, n, crop_origin, detection) -> None:
        ok = not detection
        det = Detection(float(u), float(v), float(conf), ok, None if ok else str(detection[0]), False, n,
                        float(radius), "extracted", float(contrast), float(snr))
        crop, (u0, v0) = crop_origin
        self.detections[row["acquisition"]] = (det, crop, (u0, v0))
        row["pixel_source"], row["confidence"], row["u_px"], row["v_px"] = "extracted", det.confidence, u, v
        row["detection"] = detection
        if ok and det.confidence < self.quality.min_detection_confidence:
            row["detection"] = (reason("low_confidence", value=det.confidence,
                                       limit=self.quality.min_detection_confidence),)

    def second_look(self, M: np.ndarray, rms_deg: float | None = None) -> None:
        """Where the rotation ``M`` explains no candidate, look again at the pixel it predicts."""
        intr = self.geo.intrinsics
        for row in self.rows:
            if (row["pixel_source"] != "extracted" or not row["detection"] or not row["window_ok"]
                    or not np.all(np.isfinite(row["r_body"]))):
                continue
            pred = cam_to_pixel(M @ row["r_body"], intr)
            if not np.all(np.isfinite(pred)):
                continue
            sigma_deg = rms_deg if rms_deg else max(np.degrees(row["sigma_rad"]), 0.1)
            sigma_px = float(intr.K[0, 0] * np.radians(max(2.0 * sigma_deg, 0.1)))
            image = self.read(row["image"])
            expected = self.px_m / row["range_m"] if self.px_m and np.isfinite(row["range_m"]) else None
            det = detect_target(image, predicted_uv=pred, predicted_sigma_px=sigma_px, expected_radius_px=expected)
            if det.ok and self._static_at(row["acquisition"], det.u_px, det.v_px):
                continue      # the consensus found static background there (a lamp, a fixture): never the target
            if det.ok:
                self._set(row, det.u_px, det.v_px, det.confidence, det.radius_px, det.contrast, det.snr,
                          det.n_candidates, _crop(image, det.u_px, det.v_px, det.radius_px), ())
                self.candidates[row["acquisition"]] = [
                    (c, "chosen (second look)" if np.hypot(c.u_px - det.u_px, c.v_px - det.v_px) <= 1.0 else v)
                    for c, v in self.candidates.get(row["acquisition"], [])]
            elif expected and 0.0 < (outside := outside_frame_px(pred, expected, intr)) < 2.0 * expected:
                row["detection"] = (reason("cut_by_border", u=float(pred[0]), v=float(pred[1]), radius=expected,
                                           outside=outside),)

    def _static_at(self, acquisition, u_px: float, v_px: float, tol_px: float = STATIC_TOL_PX) -> bool:
        """Whether a candidate of this image judged static background lies within ``tol_px`` of (u, v)."""
        return any(v.startswith(STATIC_VERDICT) and np.hypot(c.u_px - u_px, c.v_px - v_px) <= tol_px
                   for c, v in self.candidates.get(acquisition, []))

    def first_look_alone(self) -> None:
        """Without a consensus (fewer than three usable images): each image judged alone against the
        nominal mounting's prediction (or the strongest blob without one)."""
        g, intr = self.geo, self.geo.intrinsics
        sigma_px = float(intr.K[0, 0] * np.radians(g.nominal_sigma_deg))
        for row in self.rows:
            if row["acquisition"] not in self.sets:
                continue
            pred = None
            if g.M_nominal is not None and np.all(np.isfinite(row["r_body"])):
                pred = cam_to_pixel(g.M_nominal @ row["r_body"], intr)
                pred = pred if np.all(np.isfinite(pred)) else None
            image = self.read(row["image"])
            det = detect_target(image, predicted_uv=pred, predicted_sigma_px=sigma_px)
            detail = () if det.ok else (reason("ambiguous" if det.ambiguous else "not_found", detail=det.reason,
                                               predicted=pred is not None),)
            self._set(row, det.u_px, det.v_px, det.confidence, det.radius_px, det.contrast, det.snr,
                      det.n_candidates, _crop(image, det.u_px, det.v_px, det.radius_px), detail)
            self.candidates[row["acquisition"]] = [(c, "judged alone" if c.ok else c.reason)
                                                   for c in self.sets[row["acquisition"]].candidates]

    def table(self) -> pd.DataFrame:
        out = []
        for r in self.rows:
            reasons = tuple(r["window_reasons"]) + r["damaged"] + tuple(r["detection"])
            out.append({**{k: r[k] for k in POINT_COLUMNS[:8]}, "reasons": reasons, "reason": text(reasons),
                        "used": r["window_ok"] and not (r["detection"] or r["damaged"])})
        return pd.DataFrame(out, columns=list(POINT_COLUMNS))


#: a stated target diameter is confirmed when the chosen discs measure within this factor of it
SIZE_TOLERANCE = 1.25


def _size_disagrees(ident: _Identifier, result, rows) -> str | None:
    """Why the first pass searched among discs of the wrong size (None when the searched diameter
    ``ident.diameter_m`` is confirmed): no unambiguous consensus, under half of the images with a chosen
    candidate, or a median measured diameter (chosen radius x RTK range) more than :data:`SIZE_TOLERANCE`
    from the searched one."""
    voters = sum(bool(r["window_ok"] and np.all(np.isfinite(r["r_body"]))) for r in rows)
    if result is None and voters < 3:
        return None     # too few images for a consensus either way: each is judged alone (first_look_alone)
    if result is None or result.ambiguous:
        return "found no consistent target among the discs of that size"
    chosen = _n_chosen(rows)
    if chosen < 0.5 * len(rows):
        return f"found the target in only {chosen} of {len(rows)} images among the discs of that size"
    measured = _measured_diameter_m(ident)
    stated = ident.diameter_m
    if measured is None or not 1 / SIZE_TOLERANCE <= measured / stated <= SIZE_TOLERANCE:
        return ("does not match the chosen discs" if measured is None else
                f"does not match the chosen discs, {measured:.3f} m across at their RTK ranges")
    return None


def _ambiguity(camera_id, result) -> SolveError:
    b, r = result.best, result.runner_up
    fmt = lambda h: (f"yaw {h.ypr_deg()[0]:.2f}, pitch {h.ypr_deg()[1]:.2f}, roll {h.ypr_deg()[2]:.2f} deg "  # noqa: E731
                     f"({h.n_inliers} images, score {h.score:.1f})")
    return SolveError(f"camera {camera_id}: target identification is ambiguous: two assignments of the candidates "
                      f"explain the data alike: {fmt(b)} and {fmt(r)}; state nominal_ypr_deg (and nominal_sigma_deg) "
                      "or pick the pixels in pixels.csv", camera=camera_id)


def _n_chosen(rows) -> int:
    """The images of a points table's rows whose target the consensus chose."""
    return sum(bool(np.isfinite(r["u_px"])) for r in rows)


def _measured_diameter_m(ident: _Identifier) -> float | None:
    """The chosen discs' diameter (m): median radius x RTK range / focal length (None: none at a known range)."""
    return 2.0 * ident.px_m / float(ident.geo.intrinsics.K[0, 0]) if ident.px_m else None


def _confirmed_diameter_m(ident: _Identifier, result, rows) -> float | None:
    """:func:`_measured_diameter_m` if an unambiguous consensus chose the target in half the images, else None."""
    chosen = _n_chosen(rows)
    if result is None or result.ambiguous or chosen < 0.5 * len(rows):
        return None
    return _measured_diameter_m(ident)


def identify_targets(session, acq: pd.DataFrame, geo: CameraGeometry, *, progress,
                     cache: SolveCache | None = None, size_hint_m: float | None = None) -> Identification:
    """Find the target in every image of one camera (see the module docstring). ``cache``: its
    ``candidates`` store keeps each image's candidate search between solves (None: nothing kept);
    ``size_hint_m``: a target diameter (m) measured in another camera, searched for first when the session
    states none (:func:`~boresight.estimate.pipeline.size_hint_from`). Raises ``SolveError`` when two
    assignments explain the images equally well."""
    store = cache.candidates if cache is not None else None
    stated = session.target_diameter_m
    diameter = stated if stated is not None else size_hint_m
    ident = _Identifier(session, acq, geo, progress, diameter)
    ident.candidates_pass(store)
    result, rows, _, _ = ident.identify()
    warnings = []
    if diameter is not None and (why := _size_disagrees(ident, result, rows)):
        if stated is not None:
            warnings.append(f"[target] diameter_m = {stated:g} m {why}: the targets were identified again among "
                            "discs of every size")
        ident = _Identifier(session, acq, geo, NullProgress())
        ident.candidates_pass(store)
        result, rows, _, _ = ident.identify()
    measured = _confirmed_diameter_m(ident, result, rows)    # for the cameras after it
    if geo.M_nominal is None:
        warnings.append("no nominal_ypr_deg stated: the target was identified by consensus alone and the "
                        "plausibility check against the nominal mounting is off")
    if result is None:
        ident.first_look_alone()
    elif result.ambiguous:
        raise _ambiguity(geo.camera_id, result)
    else:
        ident.second_look(result.best.M_cam_body)
    return Identification(ident.table(), dict(ident.detections), dict(ident.candidates), tuple(warnings), result,
                          measured)
