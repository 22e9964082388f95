"""The results of a solve, made whole when they are made and frozen: per camera its :class:`CameraResult`
(the alignment, then its uncertainty, then the warnings of both), per session a :class:`SessionResult`.
:mod:`boresight.estimate.serialise` turns them into result.json."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import pandas as pd

from ..formats.session import Declination, Session
from .align import Alignment
from .datum import DatumResult
from .identify import Identification
from .observations import CameraObservations
from .pod import PodUncertainty
from .uncertainty import CameraUncertainty

__all__ = ["CameraResult", "SessionResult"]


@dataclass(frozen=True)
class CameraResult:
    """One camera: ``alignment`` (rotation, residuals, points), ``uncertainty`` (``None`` when not asked
    for), ``identification`` (the points table, each image's detection and candidates:
    :class:`boresight.estimate.identify.Identification`), ``warnings`` (identification, uncertainty) and, when
    sampled, ``posterior`` (:func:`boresight.estimate.posterior.posterior_result`)."""

    alignment: Alignment
    uncertainty: CameraUncertainty | None
    identification: Identification
    warnings: tuple[str, ...] = ()
    posterior: dict | None = None

    @property
    def detections(self) -> Mapping:
        """{acquisition: (Detection, crop, (u0, v0))} of the extracted images (the identification's)."""
        return self.identification.detections

    @property
    def id(self) -> str:
        return self.alignment.camera_id

    @property
    def M_cam_body(self) -> np.ndarray:
        return self.alignment.M_cam_body

    @property
    def ypr_deg(self) -> tuple[float, float, float]:
        return self.alignment.ypr_deg

    @property
    def rms_deg(self) -> float:
        return self.alignment.rms_deg

    @property
    def points(self) -> pd.DataFrame:
        return self.alignment.points

    @property
    def observations(self) -> CameraObservations:
        return self.alignment.observations

    @property
    def n_used(self) -> int:
        return self.alignment.n_used

    @property
    def mc_draws_rad(self) -> np.ndarray | None:
        return None if self.uncertainty is None else self.uncertainty.mc_draws_rad


@dataclass(frozen=True)
class SessionResult:
    """A solved session: the loaded ``session``, the ``acquisitions`` table
    (:func:`boresight.estimate.windows.acquisition_table`), the ``cameras`` in session order and the
    ``declination`` applied; ``pod``: the cameras' joint uncertainty and relative rotations (``None``
    without uncertainty); ``datum``: the cameras and the AHRS in the body axes the session's ``[[marks]]``
    define (:mod:`boresight.estimate.datum`; ``None`` without marks or without uncertainty)."""

    session: Session
    acquisitions: pd.DataFrame
    cameras: Mapping[str, CameraResult]
    declination: Declination
    pod: PodUncertainty | None = None
    datum: DatumResult | None = None
