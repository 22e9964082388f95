"""Target extraction accuracy and robustness on rendered images with a known centre.

Prints a table (rms / max centre error per condition; the wrong-detection count over N images with
distractors and clutter) and writes benchmarks/out/target_extraction.png.

    .venv/bin/python benchmarks/bench_target_extraction.py [--n-robust 1000] [--n 30]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from boresight.image.render import render_target_image  # noqa: E402
from boresight.image.target import detect_target, thumbnail  # noqa: E402

OUT = Path(__file__).parent / "out"


def accuracy(n, rng, width=640, height=480, radius=10.0, kind="mono8", contrast=0.5, blur=1.0, noise=0.01,
             background="gradient"):
    """rms and max centre error (px), not-ok count and median time per image over n random centres."""
    err, failed, times = [], 0, []
    for _ in range(n):
        c = rng.uniform([radius + 20, radius + 20], [width - radius - 20, height - radius - 20])
        img = render_target_image(width, height, c, radius, kind=kind, contrast=contrast, blur_sigma_px=blur,
                                  noise_sigma=noise, background=background, rng=rng)
        t = time.process_time()  # CPU time: the machine may be shared
        det = detect_target(img, expected_radius_px=radius)
        times.append(time.process_time() - t)
        if not det.ok:
            failed += 1
            continue
        err.append(np.hypot(det.u_px - c[0], det.v_px - c[1]))
    err = np.array(err) if err else np.array([np.nan])
    return dict(rms=float(np.sqrt(np.mean(err**2))), max=float(np.max(err)), failed=failed,
                ms=1e3 * float(np.median(times)))


def robustness(n, rng, psig=15.0):
    """n images (mono8/rgb8 640x480, ir16 320x240, random polarity, radius, blur, noise) with clutter and 1-4
    distractors (amplitude 0.3-1.3 x the target's, radius 0.6-1.5 x); the prediction is off by N(0, psig)
    and in a third of the images the first distractor is placed at N(prediction, 2 psig) (adversarial).
    Counts right / wrong (ok but > 2 px off) / ambiguous / not found; keeps wrong cases as examples."""
    counts = dict(right=0, wrong=0, ambiguous=0, not_found=0)
    errs, examples = [], []
    for i in range(n):
        kind = ("mono8", "rgb8", "ir16")[i % 3]
        w, h, rad = (320, 240, rng.uniform(4, 8)) if kind == "ir16" else (640, 480, rng.uniform(6, 15))
        c = rng.uniform([30, 30], [w - 30, h - 30])
        pred = c + rng.normal(0, psig, 2)
        dis = []
        for k in range(rng.integers(1, 5)):
            for _ in range(100):
                p = (pred + rng.normal(0, 2 * psig, 2)) if (k == 0 and i % 3 == 1) else rng.uniform([10, 10],
                                                                                                   [w - 10, h - 10])
                if np.hypot(*(p - c)) > 3 * rad and 5 < p[0] < w - 5 and 5 < p[1] < h - 5:
                    break
            dis.append((p[0], p[1], rad * rng.uniform(0.6, 1.5), 0.5 * rng.uniform(0.3, 1.3)))
        img = render_target_image(w, h, c, rad, kind=kind, background="clutter", distractors=dis,
                                  polarity=int(rng.choice([1, -1])), noise_sigma=rng.uniform(0.005, 0.02),
                                  blur_sigma_px=rng.uniform(0.7, 1.5), rng=rng)
        det = detect_target(img, predicted_uv=pred, predicted_sigma_px=psig, expected_radius_px=rad)
        wrong = False
        if det.ok:
            e = np.hypot(det.u_px - c[0], det.v_px - c[1])
            wrong = e > 2
            counts["wrong" if wrong else "right"] += 1
            if not wrong:
                errs.append(e)
        else:
            counts["ambiguous" if det.ambiguous else "not_found"] += 1
        if wrong:
            print(f"  WRONG image {i}: truth {c}, prediction {pred}, distractors {dis}, {det}")
            examples.insert(0, (img, det, c))
        elif len(examples) < 4 and (i % 3 == 1 or not det.ok):
            examples.append((img, det, c))
    return counts, float(np.sqrt(np.mean(np.square(errs)))), examples


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=30, help="images per accuracy condition")
    ap.add_argument("--n-robust", type=int, default=1000, help="images with distractors")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    rng = np.random.default_rng(args.seed)
    OUT.mkdir(parents=True, exist_ok=True)

    rows = []
    print(f"{'condition':44s} {'rms px':>8s} {'max px':>8s} {'not ok':>6s} {'cpu ms':>7s}")

    def run(label, **kw):
        r = accuracy(args.n, rng, **kw)
        rows.append((label, kw, r))
        print(f"{label:44s} {r['rms']:8.4f} {r['max']:8.4f} {r['failed']:6d} {r['ms']:7.1f}")
        return r

    for rad in (10, 15, 20):
        run(f"paper visible 1280x960 mono8 r={rad}", width=1280, height=960, radius=rad)
    run("paper visible 1280x960 rgb8 r=15", width=1280, height=960, radius=15, kind="rgb8")
    for rad in (5, 6, 8):
        run(f"paper IR 320x240 ir16 r={rad}", width=320, height=240, radius=rad, kind="ir16")
    sweeps = {"radius_px": [3, 5, 8, 12, 20, 30], "contrast": [0.03, 0.05, 0.1, 0.2, 0.5],
              "blur_sigma_px": [0.3, 0.5, 1.0, 2.0, 3.0], "noise_sigma": [0.003, 0.01, 0.02, 0.05, 0.1]}
    keymap = {"radius_px": "radius", "contrast": "contrast", "blur_sigma_px": "blur", "noise_sigma": "noise"}
    sweep_res = {}
    for name, values in sweeps.items():
        sweep_res[name] = [run(f"sweep 640x480 mono8 {name}={v}", **{keymap[name]: v}) for v in values]
    run("clutter 640x480 mono8 r=10", background="clutter")
    run("clutter 640x480 ir16 r=10", background="clutter", kind="ir16")

    t = time.process_time()
    counts, rms_robust, examples = robustness(args.n_robust, rng)
    dt = time.process_time() - t
    print(f"\nrobustness over {args.n_robust} images with clutter + distractors (prediction sigma 15 px): {counts}"
          f"; rms of right ones {rms_robust:.4f} px; {1e3 * dt / args.n_robust:.0f} cpu ms/img (render + detect)")

    fig, axes = plt.subplots(2, 4, figsize=(15, 7))
    for ax, (name, values) in zip(axes[0], sweeps.items()):
        ax.semilogy(values, [r["rms"] for r in sweep_res[name]], "o-", label="rms")
        ax.semilogy(values, [r["max"] for r in sweep_res[name]], "s--", label="max")
        ax.axhline(0.05, color="k", lw=0.8, ls=":")
        ax.set_xlabel(name)
        ax.set_ylabel("centre error (px)")
        ax.legend()
        ax.grid(True, which="both", alpha=0.3)
    for ax, (img, det, c) in zip(axes[1], examples):
        ax.imshow(thumbnail(img, det, 96)[:, :, ::-1])
        ax.set_title(f"ok={det.ok} err={np.hypot(det.u_px - c[0], det.v_px - c[1]):.2f}px"
                     if det.ok else (det.reason or "")[:40], fontsize=8)
        ax.axis("off")
    fig.suptitle(f"target extraction (640x480 mono8 base: r=10, contrast 0.5, blur 1, noise 0.01); "
                 f"robustness {counts}", fontsize=9)
    fig.tight_layout()
    fig.savefig(OUT / "target_extraction.png", dpi=110)
    print(f"wrote {OUT / 'target_extraction.png'}")


if __name__ == "__main__":
    main()
