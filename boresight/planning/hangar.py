"""The hangar the targets are placed in: the floor, the heights the target's stands and masts reach, and the
free room ahead of the cameras; a pod layout that fits it, and the distance its predicted sigma chooses.

**Inputs** (:class:`Hangar`): ``floor_m``, the floor this far below the reference camera's projection centre
along the local down; ``target_height_m = (lo, hi)``, the heights above the floor the target's phase centre
can be held at; ``room_m``, the longest distance ahead of the cameras (horizontal, along the nose) that is
free. session.toml ``[hangar]`` states them, ``plan --floor-m D --target-height-m LO HI --room-m X`` too (an
option wins over the file); what is not stated takes :data:`DEFAULTS` and is said (``stated`` lists the keys
that were given).

**Frames.** Positions are in body axes from the (common) projection centre, as in
:func:`boresight.planning.pod.pod_layout`. The local level frame is NED through ``M_ned_body`` (the transpose
of ``M321(heading, pitch, roll)``: a recorded session's mean parked attitude; level, the identity, before a
test). A position's height above the floor is ``floor_m - down``, ``down`` its NED down component; its
distance ahead is its horizontal component along the nose's horizontal direction.

**Layout** (:func:`band_grid`): each camera's grid of target directions (rows of its image, as
:func:`boresight.planning.layout.grid_directions`) is laid over the part of its view whose targets at the
distance are inside the reachable band and the room: the grid's image rows between the highest and lowest
rows whose every position fits, its columns over ``spread`` of the frame, the shape (nx x ny) chosen for that
window's aspect. A narrow camera gets its own such subset when the reference camera's positions do not
spread over its view (:func:`~boresight.planning.pod.pod_layout`'s rule).

**Distance** (:func:`choose_distance`): the layout is built at every candidate distance up to the room, each
camera's 1-sigma predicted by the one prediction of the planner (:func:`~boresight.planning.pod.predict_pod`),
and the shortest distance at which every camera's worst angle is within :data:`WITHIN` of the best it
reaches at any candidate distance is chosen.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError
from .layout import carrying_order, grid_shape

__all__ = ["DEFAULTS", "WITHIN", "MIN_DISTANCE_M", "Hangar", "hangar_from", "heights_above_floor_m",
           "ahead_m", "fits", "band_grid", "choose_distance"]

#: what a plan assumes where neither session.toml [hangar] nor an option says (m)
DEFAULTS = {"floor_m": 1.5, "target_height_m": (0.3, 3.0), "room_m": 20.0}
#: the chosen distance: the shortest whose every camera's worst-angle sigma is within this of its best
WITHIN = 0.05
#: the nearest distance considered (m): a target closer than this is out of focus for most lenses
MIN_DISTANCE_M = 2.0
_ROWS = 201                                  # the image rows sampled to find the band's part of a view


@dataclass(frozen=True)
class Hangar:
    """The hangar (module docstring): metres; ``stated``: the keys given (the others are :data:`DEFAULTS`)."""

    floor_m: float = DEFAULTS["floor_m"]
    target_height_m: tuple[float, float] = DEFAULTS["target_height_m"]
    room_m: float = DEFAULTS["room_m"]
    stated: tuple[str, ...] = field(default=())

    def __post_init__(self):
        lo, hi = self.target_height_m
        for name, v in (("floor_m", self.floor_m), ("room_m", self.room_m), ("target_height_m", lo),
                        ("target_height_m", hi)):
            if not np.isfinite(v):
                raise InputError(f"{v}: expected a finite number of metres", field=name)
        if not 0.0 < self.floor_m <= 50.0:
            raise InputError(f"{self.floor_m:g}: expected a floor 0 to 50 m below the cameras", field="floor_m")
        if not 0.0 <= lo < hi <= 50.0:
            raise InputError(f"[{lo:g}, {hi:g}]: expected 0 <= lo < hi <= 50 m above the floor",
                             field="target_height_m")
        if not MIN_DISTANCE_M <= self.room_m <= 1000.0:
            raise InputError(f"{self.room_m:g}: expected {MIN_DISTANCE_M:g} to 1000 m of free room ahead",
                             field="room_m")

    def to_dict(self) -> dict:
        """The plan JSON's ``hangar``: ``{floor_m, target_height_m, room_m, stated}``."""
        return {"floor_m": float(self.floor_m), "target_height_m": [float(v) for v in self.target_height_m],
                "room_m": float(self.room_m), "stated": list(self.stated)}

    @classmethod
    def from_dict(cls, d: dict) -> "Hangar":
        """The hangar of :meth:`to_dict`'s dict (the plan JSON's ``hangar``, the notebook's parameter)."""
        return cls(float(d["floor_m"]), tuple(float(v) for v in d["target_height_m"]), float(d["room_m"]),
                   tuple(d.get("stated", ())))

    def describe(self, how: str = "as options") -> str:
        """One line for the terminal: the hangar and which of it is assumed (``how``: where to state it)."""
        lo, hi = self.target_height_m
        text = (f"hangar: floor {self.floor_m:g} m below the cameras, targets {lo:g}-{hi:g} m above the floor, "
                f"{self.room_m:g} m free ahead")
        assumed = [k for k in DEFAULTS if k not in self.stated]
        if assumed:
            text += f" (assumed: {', '.join(assumed)}; state them in session.toml [hangar] or {how})"
        return text


def hangar_from(file: dict | None = None, **options) -> Hangar:
    """The :class:`Hangar` of session.toml ``[hangar]`` (``file``: its keys, or None) with the options given
    (``floor_m``, ``target_height_m``, ``room_m``; None: not given) winning over the file."""
    values, stated = dict(DEFAULTS), []
    for source in (file or {}), options:
        for k, v in source.items():
            if v is None:
                continue
            if k not in DEFAULTS:
                raise InputError(f"unknown key {k!r} (expected one of {', '.join(DEFAULTS)})", field="[hangar]")
            values[k] = tuple(float(x) for x in v) if k == "target_height_m" else float(v)
            if k not in stated:
                stated.append(k)
    return Hangar(**values, stated=tuple(k for k in DEFAULTS if k in stated))


def heights_above_floor_m(body_m, hangar: Hangar, M_ned_body=None) -> np.ndarray:
    """(N,) heights (m) above the floor of body-frame positions ``body_m`` (N, 3, from the reference camera)."""
    ned = np.atleast_2d(np.asarray(body_m, float)) @ _M(M_ned_body).T
    return hangar.floor_m - ned[:, 2]


def ahead_m(body_m, M_ned_body=None) -> np.ndarray:
    """(N,) horizontal distances (m) ahead of the cameras, along the nose's horizontal direction."""
    M = _M(M_ned_body)
    nose = M[:2, 0] / np.linalg.norm(M[:2, 0])
    ned = np.atleast_2d(np.asarray(body_m, float)) @ M.T
    return ned[:, :2] @ nose


def fits(body_m, hangar: Hangar, M_ned_body=None) -> np.ndarray:
    """(N,) True where a position is inside the reachable band of heights and the free room."""
    h = heights_above_floor_m(body_m, hangar, M_ned_body)
    lo, hi = hangar.target_height_m
    eps = 1e-9
    return (h >= lo - eps) & (h <= hi + eps) & (ahead_m(body_m, M_ned_body) <= hangar.room_m + eps)


def _M(M_ned_body) -> np.ndarray:
    return np.eye(3) if M_ned_body is None else np.asarray(M_ned_body, float)


def band_grid(cam, n: int, distance_m: float, spread: float, hangar: Hangar, M_ned_body=None):
    """The grid of ``n`` positions of camera ``cam`` (:class:`~boresight.planning.cameras.PlanCamera`) at
    ``distance_m`` along its axis inside the hangar (module docstring): (body positions (n, 3) in the
    carrying order, tan coordinates (n, 2) in the cam frame, grid steps (2,)), the signature of
    :func:`boresight.planning.pod.pod_layout`'s grids. ``InputError`` when no row of its view fits."""
    hfov, vfov = cam.intrinsics.fov_deg
    ty_max = spread * np.tan(np.radians(hfov) / 2)
    tz = spread * np.tan(np.radians(vfov) / 2) * np.linspace(-1, 1, _ROWS)
    cols = np.array([-ty_max, 0.0, ty_max])
    T = np.stack(np.meshgrid(cols, tz, indexing="ij"), -1).reshape(-1, 2)
    body = distance_m * np.column_stack([np.ones(len(T)), T]) @ cam.M_cam_body
    ok = fits(body, hangar, M_ned_body).reshape(len(cols), _ROWS).all(axis=0)
    if not ok.any():
        raise InputError(f"camera {cam.id}: no row of its view at {distance_m:.2f} m is inside the hangar (targets "
                         f"{hangar.target_height_m[0]:g}-{hangar.target_height_m[1]:g} m above a floor "
                         f"{hangar.floor_m:g} m below, {hangar.room_m:g} m ahead)", field="hangar")
    # the longest run of rows that fit
    best, start = (0, 0), None
    for i, good in enumerate(np.append(ok, False)):
        if good and start is None:
            start = i
        elif not good and start is not None:
            best = max(best, (i - start, start), key=lambda r: r[0])
            start = None
    z0, z1 = tz[best[1]], tz[best[1] + best[0] - 1]
    aspect_v = np.degrees(2 * np.arctan(max((z1 - z0) / 2, 1e-9)))
    nx, ny = grid_shape(n, np.degrees(2 * np.arctan(ty_max)), aspect_v)
    ty = np.linspace(-ty_max, ty_max, nx) if nx > 1 else np.zeros(1)
    tzs = np.linspace(z0, z1, ny) if ny > 1 else np.array([(z0 + z1) / 2])
    Y, Z = np.meshgrid(ty, tzs, indexing="ij")                                 # index ix * ny + iz
    tan = np.stack([Y.ravel(), Z.ravel()], -1)[carrying_order(nx, ny)]
    steps = np.array([2 * ty_max / (nx - 1) if nx > 1 else np.inf, (z1 - z0) / (ny - 1) if ny > 1 else np.inf])
    return distance_m * np.column_stack([np.ones(len(tan)), tan]) @ cam.M_cam_body, tan, steps


def choose_distance(predict, hangar: Hangar, *, step_m: float = 0.5) -> dict:
    """The distance (module docstring): ``predict(distance_m)`` -> {camera id: (3,) 1-sigma deg} of the
    hangar layout at that distance (None when it cannot be laid there). Returns ``{"distance_m", "within",
    "sweep": [{"distance_m", "sigma_deg": {id: [y, p, r]} or None}]}``."""
    ds = np.arange(MIN_DISTANCE_M, hangar.room_m + 1e-9, step_m)
    sweep = []
    for d in ds:
        try:
            s = predict(float(d))
        except InputError:
            s = None
        sweep.append({"distance_m": float(d), "sigma_deg": None if s is None else
                      {k: [float(x) for x in v] for k, v in s.items()}})
    ok = [r for r in sweep if r["sigma_deg"] is not None]
    if not ok:
        raise InputError(f"no distance from {MIN_DISTANCE_M:g} to {hangar.room_m:g} m gives a layout inside the "
                         "hangar for every camera", field="hangar")
    ids = list(ok[0]["sigma_deg"])
    best = {k: min(max(r["sigma_deg"][k]) for r in ok) for k in ids}
    for r in ok:
        if all(max(r["sigma_deg"][k]) <= (1 + WITHIN) * best[k] for k in ids):
            return {"distance_m": r["distance_m"], "within": WITHIN, "sweep": sweep}
    raise AssertionError("the best distance is within WITHIN of itself")   # pragma: no cover
