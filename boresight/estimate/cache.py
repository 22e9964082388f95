"""The solve's cache seam: what a caller that solves the same, growing data again and again (``boresight
watch``) may keep between solves, passed explicitly to :func:`boresight.estimate.pipeline.solve_session`
as ``cache=`` (default None: nothing is cached, the solve is the plain one).

:class:`SolveCache` holds three dict-like stores (any ``MutableMapping``; None: that step is not cached):

- ``candidates``: per image, the full-frame candidate search of :mod:`boresight.estimate.identify` (decoding
  and :func:`~boresight.image.candidates.find_candidates`, most of a solve's time), keyed by
  :func:`candidates_key` -- the camera id, the image's SHA-256 as the session recorded it when the image was
  read (so the provenance is of the pixels used), the image size the camera's intrinsics expect and the disc
  radius searched for (``[target] diameter_m`` at the row's range; None: every size). Value:
  ``(CandidateSet, crops)``, the crops around each plausible candidate. An image without a recorded SHA-256
  is searched every time.
- ``windows``: per acquisition window its row of :func:`~boresight.estimate.windows.acquisition_table`
  (averages and gates), keyed by :func:`window_keys` -- the content of that window's AHRS samples and target
  epochs and every session setting the row depends on (a log that grows leaves a closed window's key alone).
- ``uncertainty``: per camera its analytic :func:`~boresight.estimate.uncertainty.camera_uncertainty`, keyed
  by :func:`observations_key` -- the content of its observations and its rotation (a camera whose points did
  not change keeps its uncertainty).

The keys are content keys: a hit gives what the step would compute, so a cached solve equals the uncached
one. The values are the library's objects of this process (not meant to be written to disk: a new version of
the library may compute them differently). Nothing here reassigns anything: the steps are called through
:func:`cached_acquisition_table`, :func:`cached_camera_uncertainty` and the identification's ``cache``.
"""

from __future__ import annotations

import dataclasses
import hashlib
from collections.abc import MutableMapping
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import pandas as pd

from .uncertainty import camera_uncertainty
from .windows import acquisition_table

__all__ = ["SolveCache", "candidates_key", "window_keys", "observations_key", "cached_acquisition_table",
           "cached_camera_uncertainty"]


@dataclass(frozen=True)
class SolveCache:
    """The stores of the module docstring; each a ``MutableMapping`` or None (that step not cached)."""

    candidates: MutableMapping | None = None
    windows: MutableMapping | None = None
    uncertainty: MutableMapping | None = None

    @classmethod
    def in_memory(cls) -> SolveCache:
        """A cache of three empty dicts (what ``boresight watch`` keeps between updates)."""
        return cls({}, {}, {})


def candidates_key(camera_id: str, sha256: str | None, intrinsics, expected_radius_px=None) -> tuple | None:
    """The ``candidates`` key of one image of ``camera_id`` whose bytes have SHA-256 ``sha256`` (hex; None:
    not recorded, not cached), decoded to the ``intrinsics``' width x height (px) and searched for discs of
    about ``expected_radius_px`` (None: every size)."""
    if not sha256:
        return None
    size = None if expected_radius_px is None else round(float(expected_radius_px), 6)
    return camera_id, sha256, int(intrinsics.width), int(intrinsics.height), size


def _update(h, value) -> None:
    """Feed ``value`` into the hash ``h``: arrays by dtype, shape and bytes, dataclasses field by field."""
    if isinstance(value, np.ndarray):
        h.update(repr((value.dtype.str, value.shape)).encode())
        h.update(np.ascontiguousarray(value).tobytes())
    elif dataclasses.is_dataclass(value) and not isinstance(value, type):
        h.update(type(value).__name__.encode())
        for f in dataclasses.fields(value):
            if f.compare:                        # Intrinsics.extra: not part of what a camera is
                _update(h, getattr(value, f.name))
    elif isinstance(value, (tuple, list)):
        h.update(b"(%d" % len(value))
        for v in value:
            _update(h, v)
        h.update(b")")
    else:
        h.update(repr(value).encode() + b"\0")


def _columns(frame: pd.DataFrame, cols) -> list[tuple[bytes, np.ndarray]]:
    """Each column of ``cols`` as (its name, an array whose bytes are its content: object columns by pandas'
    value hash)."""
    out = []
    for c in cols:
        v = frame[c].to_numpy()
        if v.dtype == object:
            v = pd.util.hash_pandas_object(frame[c], index=False).to_numpy()
        out.append((str(c).encode() + b"\0", v))
    return out


def window_keys(session) -> list[str]:
    """The ``windows`` key of each acquisition of ``session`` (in its order): the window's id and times,
    the AHRS samples and the target's epochs (and their covariances) inside ``[start, end]``, and the
    settings the window's row depends on (quality gates, declination, heading reference, errors, phase
    centre, the RTK file's layout and name)."""
    settings = hashlib.sha256()
    _update(settings, (session.quality, session.declination, session.heading_reference, session.errors,
                       session.phase_centre, session.target.layout, Path(session.target.path).name))
    epochs = session.target.epochs
    logs = [(session.ahrs["time"].to_numpy(), _columns(session.ahrs, ["time", "heading_deg", "pitch_deg",
                                                                      "roll_deg"])),
            (epochs["time"].to_numpy(), _columns(epochs, epochs.columns)
             + [(b"cov\0", np.asarray(session.target.cov_ecef_m2))])]
    keys = []
    for acq in session.acquisitions.itertuples(index=False):
        start, end = np.datetime64(acq.start, "ns"), np.datetime64(acq.end, "ns")
        h = settings.copy()
        _update(h, (str(acq.id), str(start), str(end)))
        for t, columns in logs:
            w = slice(int(np.searchsorted(t, start, "left")), int(np.searchsorted(t, end, "right")))
            for name, v in columns:
                h.update(name)
                _update(h, v[w])
        keys.append(h.hexdigest())
    return keys


def observations_key(obs, M) -> str:
    """The ``uncertainty`` key of a camera's observations ``obs`` (``CameraObservations``) and its rotation
    ``M`` (``M_cam_body``)."""
    h = hashlib.sha256()
    _update(h, np.asarray(M, float))
    _update(h, obs)
    return h.hexdigest()


def cached_acquisition_table(session, cache: SolveCache | None = None) -> pd.DataFrame:
    """:func:`~boresight.estimate.windows.acquisition_table` of ``session``, each window's row taken from
    ``cache.windows`` when there (and put there when not)."""
    store = cache.windows if cache is not None else None
    if store is None or session.acquisitions.empty:
        return acquisition_table(session)
    rows = []
    for a, key in zip(session.acquisitions.itertuples(index=False), window_keys(session)):
        row = store.get(key)
        if row is None:
            one = replace(session, acquisitions=session.acquisitions[session.acquisitions["id"] == a.id])
            row = store[key] = acquisition_table(one)
        rows.append(row)
    return pd.concat(rows, ignore_index=True)


def cached_camera_uncertainty(obs, M, cache: SolveCache | None = None):
    """:func:`~boresight.estimate.uncertainty.camera_uncertainty` of ``obs`` and ``M`` (no Monte Carlo),
    taken from ``cache.uncertainty`` when there (and put there when not)."""
    store = cache.uncertainty if cache is not None else None
    if store is None:
        return camera_uncertainty(obs, M)
    key = observations_key(obs, M)
    value = store.get(key)
    if value is None:
        value = store[key] = camera_uncertainty(obs, M)
    return value
