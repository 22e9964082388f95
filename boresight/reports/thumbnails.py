"""The target crops of one camera as a mosaic, with the chosen candidate and every rejected one marked, and
the short labels of the rejection reasons (the report's legend and its table of rejected candidates)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from matplotlib.figure import Figure

from ..image.target import thumbnail
from .layout import new_figure

__all__ = ["CANDIDATE_LABELS", "candidate_label", "rejected_candidates", "plot_thumbnails"]


#: short labels of a rejected candidate's verdict (the start of its reason) and what each means
CANDIDATE_LABELS = {
    "bg": ("static background", "static background (same pixel while the target moved)"),
    "rot": ("not explained by the session's rotation", "not explained by the session's rotation"),
    "dup": ("same blob", "same blob as a stronger candidate"),
    "soft": ("edge blur", "soft blob (edge blur)"),
    "fit": ("fit did not converge", "fit did not converge"),
    "pol": ("fit converged to the opposite polarity", "opposite polarity"),
    "snr": ("contrast below", "contrast too low"),
    "size": ("radius", "radius out of range"),
    "shape": ("not disc-shaped", "not disc-shaped"),
    "far": ("", "far from the predicted pixel"),
    "coarse": ("stopped after the coarse fit", "coarse fit only"),
    "alone": ("judged alone", "judged alone (no consensus), not picked"),
}


def candidate_label(verdict: str | None) -> str:
    """The short label (:data:`CANDIDATE_LABELS`) of a rejected candidate's verdict; ``other`` when none
    fits."""
    v = verdict or ""
    if "sigma from the predicted pixel" in v:
        return "far"
    if v.startswith("outside the expected radius range"):
        return "size"
    for key, (start, _) in CANDIDATE_LABELS.items():
        if start and v.startswith(start):
            return key
    return "other"


def rejected_candidates(cam) -> list[tuple[str, object, str]]:
    """Every candidate of a camera's images that was not taken as the target: ``(acquisition, Candidate,
    verdict)`` in image order, the candidate at the pixel finally used (within 1 px: the chosen one, or the one
    a second look took) left out. Empty without an identification (pixels picked by hand)."""
    ident = getattr(cam, "identification", None)
    if ident is None:
        return []
    pixel = {p.acquisition: (p.u_px, p.v_px) for p in cam.points.itertuples(index=False)}
    out = []
    for acq, verdicts in ident.candidates.items():
        u, v = pixel.get(acq, (np.nan, np.nan))
        for cand, verdict in verdicts:
            if verdict == "chosen" or (np.isfinite(u) and np.hypot(cand.u_px - u, cand.v_px - v) <= 1.0):
                continue
            out.append((acq, cand, verdict or "rejected"))
    return out


def plot_thumbnails(cam, size_px: int | None = None, ncols: int = 12, display_px: int = 64) -> Figure:
    """Crops around every extracted target of one camera with the found centre marked (green cross: the
    chosen candidate, ok; red cross: not ok), labelled with the acquisition and the confidence (red label:
    point not used), drawn as one mosaic; every rejected candidate (:func:`rejected_candidates`) whose centre
    falls inside a crop is a small red circle with its short label (:data:`CANDIDATE_LABELS`), explained on
    a legend line below the mosaic. ``size_px`` (default: about two target diameters, at least 48 px) is
    each crop's side in the image; crops larger than ``display_px`` are shown reduced to it (area
    averaging)."""
    import cv2
    from matplotlib.patches import Rectangle

    dets = cam.detections
    if size_px is None:
        radii = [d.radius_px for d, _, _ in dets.values() if np.isfinite(d.radius_px)]
        size_px = int(max(48, 2 * np.ceil(2 * np.median(radii)))) if radii else 64
    shown = min(size_px, display_px)
    f = shown / size_px
    used = dict(zip(cam.points["acquisition"], cam.points["used"].astype(bool)))
    others = {}
    for acq, cand, verdict in rejected_candidates(cam):
        others.setdefault(acq, []).append((cand, candidate_label(verdict)))
    n = len(dets)
    ncols = max(1, min(ncols, n))
    nrows = max(1, int(np.ceil(n / ncols)))
    gap, label = 2, 14  # px between crops, px for the label above each crop
    cell_w, cell_h = max(shown, 52) + gap, shown + gap + label
    mosaic = np.full((nrows * cell_h, ncols * cell_w, 3), 255, np.uint8)
    fig = new_figure(max(3.0, ncols * cell_w / 100), max(1.2, nrows * cell_h / 100 + 0.6))
    ax = fig.subplots()
    marks, labels_shown = [], []
    for k, (acq, (det, crop, (u0, v0))) in enumerate(dets.items()):
        r, c = divmod(k, ncols)
        y0, x0 = r * cell_h + label, c * cell_w + (cell_w - gap - shown) // 2
        img = np.asarray(crop)
        if f < 1:
            img = cv2.resize(img, (max(1, round(img.shape[1] * f)), max(1, round(img.shape[0] * f))),
                             interpolation=cv2.INTER_AREA)
        # the crop's own pixel coordinates, scaled like the crop (pixel centres: (x + 0.5) f - 0.5)
        local = replace(det, u_px=(det.u_px - u0 + 0.5) * f - 0.5, v_px=(det.v_px - v0 + 0.5) * f - 0.5)
        mosaic[y0:y0 + shown, x0:x0 + shown] = thumbnail(img, local, shown)[:, :, ::-1]
        ax.text(x0 + shown / 2, y0 - 2, f"{acq} {det.confidence:.2f}", ha="center", va="bottom", fontsize=6.5,
                color="k" if used.get(acq, False) else "tab:red")
        # where thumbnail() put its window in the scaled crop: centred on the detection (or the crop's centre)
        found = np.isfinite(local.u_px) and np.isfinite(local.v_px)
        cu, cv_ = (local.u_px, local.v_px) if found else ((img.shape[1] - 1) / 2, (img.shape[0] - 1) / 2)
        tu0, tv0 = int(round(cu)) - shown // 2, int(round(cv_)) - shown // 2
        h_crop, w_crop = np.asarray(crop).shape[:2]
        for cand, short in others.get(acq, []):
            if not (u0 - 0.5 <= cand.u_px < u0 + w_crop - 0.5 and v0 - 0.5 <= cand.v_px < v0 + h_crop - 0.5):
                continue                                     # outside the crop the report holds
            x = (cand.u_px - u0 + 0.5) * f - 0.5 - tu0
            y = (cand.v_px - v0 + 0.5) * f - 0.5 - tv0
            if not (-0.5 <= x < shown - 0.5 and -0.5 <= y < shown - 0.5):
                continue                                     # outside the part shown
            marks.append((x0 + x, y0 + y, max(2.5, min(cand.radius_px * f, 6.0)), short,
                          Rectangle((x0 - 0.5, y0 - 0.5), shown, shown)))
            labels_shown.append(short)
    ax.imshow(mosaic, interpolation="nearest")
    _draw_marks(ax, marks)
    ax.set_axis_off()
    if n == 0:
        ax.text(0.5, 0.5, "no extracted target (pixels picked by hand)", ha="center", va="center",
                transform=ax.transAxes)
    scale = f"{size_px} px crops" + (f" shown at {shown} px" if shown < size_px else "")
    sep = " " if fig.get_figwidth() >= 6.0 else "\n"
    ax.set_title(f"{cam.id}: target {scale}{sep}(label: acquisition, confidence; red = not used)", fontsize=9)
    fig.supxlabel(_legend_text(labels_shown), fontsize=7, wrap=True)
    return fig


def _draw_marks(ax, marks) -> None:
    """The rejected candidates inside the crops: a red circle and its short label, clipped to its cell."""
    import matplotlib.patheffects as pe
    from matplotlib.patches import Circle

    for x, y, rad, short, cell in marks:
        cell.set_transform(ax.transData)
        circle = Circle((x, y), rad, fill=False, ec="tab:red", lw=0.9)
        ax.add_patch(circle)
        circle.set_clip_path(cell)
        t = ax.text(x + rad * 0.7 + 1, y - rad * 0.7 - 1, short, color="tab:red", fontsize=5.5, ha="left",
                    va="bottom", path_effects=[pe.withStroke(linewidth=1.5, foreground="white")])
        t.set_clip_path(cell)


def _legend_text(labels_shown) -> str:
    """The line below the mosaic: the crosses, and each short label shown with what it means."""
    keys = list(dict.fromkeys(labels_shown))
    legend = "green +: the chosen candidate (the target); red +: not usable"
    if keys:
        return legend + "; red o: rejected candidate in the crop: " + ", ".join(
            f"{k} = {CANDIDATE_LABELS[k][1] if k in CANDIDATE_LABELS else 'other reason'}" for k in keys)
    return legend + "; no rejected candidate inside the crops"
