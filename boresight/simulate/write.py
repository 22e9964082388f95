"""Writing a drawn simulated session (:class:`~boresight.simulate.draw.SimulatedSession`) as a session
folder (format v1) with its truth.json; :func:`simulate_session` draws and writes in one call."""

from __future__ import annotations

import json
import os
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import cv2
import numpy as np
import tomli_w

from ..formats import rtklib
from ..formats.intrinsics import write_intrinsics
from ..formats.paths import check_folder_output, replacing_folder
from ..image.render import render_target_image
from .config import make_config
from .draw import SimulatedSession, draw_session, iso_times

__all__ = ["simulate_session", "write_session"]

#: the entries of a session folder simulate writes (never replaced when another wrote them)
SESSION_ENTRIES = ("session.toml", "acquisitions.csv", "ahrs.csv", "truth.json", "gnss", "intrinsics", "images")


def _render(out: Path, job, blank: bool = False) -> None:
    path, w, h, uv, r, kw = job
    if blank:
        img = np.full((h, w, 3) if kw["kind"] == "rgb8" else (h, w), 128 if kw["kind"] != "ir16" else 8000,
                      np.uint16 if kw["kind"] == "ir16" else np.uint8)
    else:
        img = render_target_image(w, h, uv, r, **kw)
    # noise-dominated pixels: no row filter + Huffman only is 2x faster than the default and as small
    ok, buf = cv2.imencode(".png", img, [cv2.IMWRITE_PNG_COMPRESSION, 1, cv2.IMWRITE_PNG_FILTER,
                                         cv2.IMWRITE_PNG_FILTER_NONE, cv2.IMWRITE_PNG_STRATEGY,
                                         cv2.IMWRITE_PNG_STRATEGY_HUFFMAN_ONLY])
    (out / path).write_bytes(buf.tobytes())


def write_session(sim: SimulatedSession, out, *, overwrite: bool = False) -> dict:
    """Write ``sim`` into the folder ``out`` and return its truth. Refused if ``out`` exists and is not
    empty, unless ``overwrite``: then only what ``boresight simulate`` wrote there (its marker,
    ``formats.paths.replacing_folder``) is replaced, atomically; a real session's files are never replaced,
    anything else in the folder is kept."""
    with replacing_folder(out, command="simulate", force=overwrite, option="OUT", names=SESSION_ENTRIES) as tmp:
        return _write(sim, tmp)


def _write(sim: SimulatedSession, out: Path) -> dict:
    scale = sim.time_scale
    a = sim.ahrs
    with open(out / "ahrs.csv", "w", newline="") as f:
        f.write("time,heading_deg,pitch_deg,roll_deg\n")
        for t, h, p, r in zip(iso_times(a["time"], scale), a["heading_deg"], a["pitch_deg"], a["roll_deg"]):
            f.write(f"{t},{h:.4f},{p:.4f},{r:.4f}\n")
    (out / "gnss").mkdir()
    for name, s in [("target", sim.target)] + list(sim.surveys.items()):
        rtklib.write_pos(out / "gnss" / f"{name}.pos", s["time"], s["xyz_m"], s["Q"], s["ns"], s["cov_ecef_m2"],
                         time_scale=scale, age_s=1.0, ratio=s["ratio"], program="boresight simulate")
    for cid, intr in sim.intrinsics.items():
        write_intrinsics(out / "intrinsics" / f"{cid}.yaml", intr)
    for cid in sim.intrinsics:
        (out / "images" / cid).mkdir(parents=True)
    with ThreadPoolExecutor(max_workers=min(8, os.cpu_count() or 1)) as pool:
        list(pool.map(lambda job: _render(out, job, sim.cfg.blank_images), sim.images))
    with open(out / "acquisitions.csv", "w", newline="") as f:
        f.write(",".join(["id", "start", "end"] + list(sim.intrinsics)) + "\n")
        for row in sim.acquisitions:
            f.write(",".join(row) + "\n")
    (out / "session.toml").write_bytes(tomli_w.dumps(sim.session_toml).encode())
    truth = json.loads(json.dumps(sim.truth, default=float))  # plain JSON types
    (out / "truth.json").write_text(json.dumps(truth, indent=1) + "\n")
    return truth


def simulate_session(out, preset: str = "paper", seed: int = 0, overwrite: bool = False, **overrides) -> dict:
    """Write a simulated session folder at ``out`` and return its truth (the content of truth.json).

    ``preset``: one of :data:`~boresight.simulate.config.PRESETS` ("paper": the paper's set-up; "hard":
    clutter, gradients, distractors, blur, low contrast, some saturated targets; "faults": paper + two
    disturbed AHRS windows, a float RTK window, a wrong and a hidden target). ``overrides``: any
    :class:`~boresight.simulate.config.SimConfig` field (e.g. ``distance_m``, ``heading_deg``,
    ``time_scale="UTC"``, ``faults={category: ids}``) plus ``grid`` and ``camera_ids`` (see
    :func:`~boresight.simulate.config.make_config`). Raises ``InputError`` if ``out`` exists and is not
    empty and ``overwrite`` is false.
    """
    cfg = make_config(preset, **overrides)
    check_folder_output(out, command="simulate", force=overwrite, option="OUT",
                        names=SESSION_ENTRIES)                                # before any work
    return write_session(draw_session(cfg, seed=seed, preset=preset), out, overwrite=overwrite)
