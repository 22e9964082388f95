"""The reports' figure encoder (``reports.html.figure_png``) against the one it replaced (``savefig`` to PNG,
decode, quantize, re-encode with ``optimize``), in the same run on the same figure: time per figure, file size,
and whether the decoded pixels are identical. Every report embeds 10-20 figures. Writes
``benchmarks/out/figure_png.json``.

    python benchmarks/bench_figure_png.py [--repeat 7]
"""

from __future__ import annotations

import argparse
import io
import json
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np
from PIL import Image

from boresight.reports.html import figure_png
from boresight.reports.layout import panel_grid

OUT = Path(__file__).resolve().parent / "out" / "figure_png.json"


def savefig_then_quantize(fig, dpi: int = 100) -> bytes:
    """The encoder before: matplotlib writes a PNG, PIL decodes it, quantizes, and re-encodes with optimize."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    img = Image.open(io.BytesIO(buf.getvalue())).convert("RGB")
    img = img.quantize(256, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE)
    out = io.BytesIO()
    img.save(out, format="png", optimize=True)
    return out.getvalue()


def report_like_figure():
    """Six panels of the kind the reports draw: noisy lines with a legend, a quiver, grid lines, titles."""
    rng = np.random.default_rng(0)
    fig, axes = panel_grid(6, 3)
    for ax in axes:
        for k in range(3):
            ax.plot(np.cumsum(rng.normal(size=300)), label=f"camera {k}")
        ax.quiver(*rng.normal(size=(4, 20)))
        ax.legend()
        ax.grid(True)
        ax.set_title("residual (deg)")
    return fig


def _best(f, fig, repeat: int) -> tuple[float, bytes]:
    times, png = [], b""
    for _ in range(repeat):
        t0 = time.perf_counter()
        png = f(fig)
        times.append(time.perf_counter() - t0)
    return min(times), png


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--json", default=str(OUT))
    args = ap.parse_args()
    fig = report_like_figure()
    t_old, png_old = _best(savefig_then_quantize, fig, args.repeat)
    t_new, png_new = _best(figure_png, fig, args.repeat)
    same = np.array_equal(np.asarray(Image.open(io.BytesIO(png_old)).convert("RGB")),
                          np.asarray(Image.open(io.BytesIO(png_new)).convert("RGB")))
    print(f"savefig + re-encode: {t_old * 1e3:.0f} ms, {len(png_old) / 1e3:.1f} kB")
    print(f"figure_png         : {t_new * 1e3:.0f} ms, {len(png_new) / 1e3:.1f} kB")
    print(f"time ratio new/old {t_new / t_old:.2f}, size ratio {len(png_new) / len(png_old):.3f}, "
          f"pixels identical: {same}")
    result = {"benchmark": "figure_png", "old_s": t_old, "new_s": t_new, "time_ratio": t_new / t_old,
              "old_bytes": len(png_old), "new_bytes": len(png_new), "pixels_identical": bool(same),
              "cpus": os.cpu_count(), "machine": platform.processor() or platform.machine(),
              "python": platform.python_version()}
    Path(args.json).parent.mkdir(parents=True, exist_ok=True)
    Path(args.json).write_text(json.dumps(result, indent=2) + "\n")
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
