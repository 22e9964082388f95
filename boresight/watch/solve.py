"""The one adapter between watch and the solve: ``boresight solve``'s own pipeline on the ready windows,
with its caches (per image, per window, per camera).

:func:`solve_ready` runs :func:`boresight.estimate.pipeline.solve_session` on the folder's Session (the
same call ``boresight solve`` makes, so the status equals the solve of the same data) and
:func:`boresight.estimate.serialise.result_dict` with the ``--require-*`` overrides
(through :mod:`boresight.watch.verdicts`). A camera the solve refuses (too few points yet,
degenerate geometry) is set aside with the refusal's sentence and the others are solved without it: their
results do not depend on it.

Speed: watch keeps one :class:`~boresight.estimate.cache.SolveCache` between updates and passes it to
the solve (``solve_session(..., cache=)``, the library's cache seam): the full-frame candidate search of
each image (decoding and :func:`~boresight.image.candidates.find_candidates`, most of a solve's time) is kept
by the image's SHA-256 (recorded when its header was read, so the provenance is of the pixels used), each
closed window's averages and gates by the content of its AHRS samples and target epochs (the logs only grow:
a closed window's do not change), and each camera's analytic uncertainty by the content of its observations
(a camera that does not see the new window keeps its observations). The consensus, the second look and the
alignment are recomputed at every update.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field, replace

from ..errors import SolveError
from ..estimate.cache import SolveCache, cached_acquisition_table
from ..estimate.pipeline import solve_session
from ..estimate.serialise import result_dict
from .verdicts import judged

__all__ = ["SolveOutcome", "new_cache", "solve_ready"]


def new_cache() -> SolveCache:
    """What watch keeps between updates: a :class:`~boresight.estimate.cache.SolveCache` of empty dicts."""
    return SolveCache.in_memory()


@dataclass(frozen=True)
class SolveOutcome:
    """``result``: the SessionResult of the solved cameras (None if none); ``data``: its result.json dict;
    ``refused``: {camera id: why it is not solved yet}; ``acquisitions``: the window table
    (:func:`~boresight.estimate.windows.acquisition_table`), also when no camera is solved;
    ``refused_n_used``: {camera id: the points a refused camera used so far} (the number its refusal names)."""

    result: object
    data: dict | None
    refused: dict
    acquisitions: object = None
    refused_n_used: dict = field(default_factory=dict)


_CAMERA = re.compile(r"camera (\S+?):")


def _refused_camera(err: SolveError, ids) -> str | None:
    cid = getattr(err, "values", {}).get("camera")
    if cid is None:
        m = _CAMERA.search(str(err))
        cid = m.group(1) if m else None
    return cid if cid in ids else None


def solve_ready(session, cache: SolveCache | None, overrides: dict | None = None) -> SolveOutcome:
    """Solve the Session of the ready windows (see the module docstring); ``cache``: kept between updates
    (:func:`new_cache`; None: nothing kept)."""
    has_image = {c.id: bool((session.acquisitions[c.id].astype(str) != "").any()) for c in session.cameras}
    refused = {cid: f"camera {cid}: no image yet" for cid, ok in has_image.items() if not ok}
    cameras = [c for c in session.cameras if has_image[c.id]]
    n_used: dict = {}
    while cameras:
        try:
            result = solve_session(replace(session, cameras=tuple(cameras)), cache=cache)
        except SolveError as err:
            cid = _refused_camera(err, [c.id for c in cameras])
            if cid is None:
                raise
            refused[cid] = str(err)
            values = getattr(err, "values", {})
            n_used[cid] = int(values.get("n_used", values.get("n", 0)))
            cameras = [c for c in cameras if c.id != cid]
            continue
        result = judged(result, overrides)
        return SolveOutcome(result, result_dict(result), refused, result.acquisitions, n_used)
    table = cached_acquisition_table(session, cache)
    return SolveOutcome(None, None, refused, table, n_used)
