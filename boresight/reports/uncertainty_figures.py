"""Figures of a solve's uncertainty: per-point influence, the error budget, the Monte Carlo against the
analytic Gaussian, the posterior (corner plot) and the solve's posterior intervals. Each takes a
``SessionResult`` or a ``CameraResult`` and returns a new figure; angles in degrees."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from ..geometry.attitude import ANGLES
from .layout import panel_grid

__all__ = ["plot_influence", "plot_error_budget", "plot_monte_carlo", "plot_posterior", "plot_posterior_intervals"]


def plot_influence(sol) -> Figure:
    """Per camera, how much each angle moves when one point is left out: ``|influence_deg|`` of every used
    point (points table, the leave-one-out change of the same estimator), bars per angle; the point that
    moves each angle most is named above its bar."""
    cams = list(sol.cameras.values())
    fig, axes = panel_grid(max(len(cams), 1), 3, 4.4, 3.5)
    for ax, cam in zip(axes, cams):
        p = cam.points[cam.points["used"].astype(bool)]
        infl = np.array([np.asarray(v, float) for v in p["influence_deg"]]).reshape(-1, 3) \
            if "influence_deg" in p else np.full((len(p), 3), np.nan)
        ok = np.all(np.isfinite(infl), axis=1)
        acq, infl = p["acquisition"].to_numpy()[ok], np.abs(infl[ok])
        x = np.arange(len(acq))
        if not len(acq):
            ax.text(0.5, 0.5, "no influence (3 points or fewer)", ha="center", va="center", transform=ax.transAxes)
        top = float(infl.max()) if len(acq) else 1.0
        named = {}                                   # point -> the angles it moves most
        for j, angle in enumerate(ANGLES):
            ax.bar(x + (j - 1) * 0.27, infl[:, j] if len(acq) else [], 0.27, color=f"C{j}", label=angle)
            if len(acq):
                named.setdefault(int(np.argmax(infl[:, j])), []).append(j)
        for k, js in named.items():   # a label at either end of the axis aligned inwards: inside the axes
            ha = "left" if x[k] < 0.2 * len(x) else ("right" if x[k] > 0.8 * (len(x) - 1) else "center")
            ax.annotate(f"{acq[k]}\n" + "\n".join(f"{ANGLES[j]} {infl[k, j]:.3f}" for j in js),
                        (x[k] + {"left": -0.4, "right": 0.4, "center": 0.0}[ha], infl[k].max()), xytext=(0, 2),
                        textcoords="offset points", ha=ha, va="bottom", fontsize=6.5, color="0.2",
                        bbox=dict(fc="white", ec="none", alpha=0.75, pad=0.4))
        lines = max((1 + len(js) for js in named.values()), default=1)
        if len(acq):
            k, j = np.unravel_index(int(np.argmax(infl)), infl.shape)
            title = f"{cam.id}: largest {acq[k]}, {ANGLES[j]} {infl[k, j]:.3f} deg"
        else:
            title = cam.id
        ax.set_xticks(x, list(acq), rotation=90, fontsize=7)
        ax.set_ylim(0, (1.3 + 0.17 * lines) * top if top > 0 else 1.0)   # room for the labels' lines
        ax.set(title=title, xlabel="point left out (acquisition)")
        ax.title.set_fontsize(9)
        ax.grid(alpha=0.3, axis="y")
        ax.legend(fontsize=7, loc="upper right")
    axes[0].set_ylabel("|change of the angle| (deg)")
    fig.suptitle("How much each angle moves when one point is left out (used points; the largest named)",
                 fontsize=10)
    return fig


def plot_error_budget(sol) -> Figure:
    """Per camera, the 1-sigma contribution (deg) of each error source to yaw, pitch and roll (bars),
    from ``CameraResult.uncertainty.error_budget_deg``; the total analytic 1-sigma as a black tick."""
    cams = [c for c in sol.cameras.values() if c.uncertainty is not None]
    fig, axes = panel_grid(max(len(cams), 1), 3, 4.4, 3.6, sharey=True)
    for ax, cam in zip(axes, cams):
        budget = cam.uncertainty.error_budget_deg
        sources = list(budget)
        x = np.arange(len(sources))
        for j, angle in enumerate(ANGLES):
            ax.bar(x + (j - 1) * 0.27, [budget[s][angle] for s in sources], 0.27, label=angle, color=f"C{j}")
        total = cam.uncertainty.sigma_deg
        for j, angle in enumerate(ANGLES):
            ax.axhline(total[angle], color=f"C{j}", ls="--", lw=0.8)
        ax.set_xticks(x, sources, rotation=35, ha="right", fontsize=8)
        ax.set(title=f"{cam.id} (dashed: total 1-sigma)")
        ax.grid(alpha=0.3, axis="y")
    axes[0].set_ylabel("1-sigma contribution (deg)")
    axes[0].legend(fontsize=8)
    return fig


def plot_monte_carlo(cam) -> Figure:
    """Histograms of the Monte Carlo errors of yaw, pitch and roll (deg) with the analytic first-order
    Gaussian drawn over them: the two propagations of the same error model, side by side."""
    draws = np.degrees(cam.mc_draws_rad)
    sigma = cam.uncertainty.sigma_deg
    fig, axes = panel_grid(3, 3, 3.6, 2.9)
    for ax, j, angle in zip(axes, range(3), ANGLES):
        x = draws[:, j]
        ax.hist(x, bins=60, density=True, color=f"C{j}", alpha=0.55, label=f"Monte Carlo ({len(x)} trials)")
        s = sigma[angle]
        grid = np.linspace(-4 * s, 4 * s, 200)
        ax.plot(grid, np.exp(-0.5 * (grid / s) ** 2) / (s * np.sqrt(2 * np.pi)), "k-", lw=1.2,
                label=f"analytic, 1-sigma {s:.3f}")
        ax.set(xlabel=f"{angle} error (deg)", ylabel="probability density (1/deg)",
               title=f"{cam.id} {angle}: MC 1-sigma {x.std(ddof=1):.3f} deg")
        ax.legend(fontsize=7)
        ax.grid(alpha=0.3)
    return fig


def plot_posterior(samples, truths=None, title: str | None = None):
    """Corner plot (``corner`` package) of the yaw, pitch, roll deviations in deg; ``truths`` in rad.
    Each diagonal panel's title gives the median and the 16-84 % interval on two short lines, so that no
    title reaches into its neighbour."""
    import corner
    import matplotlib.pyplot as plt

    x = np.degrees(np.asarray(samples, float))
    fig = plt.figure(figsize=(8.4, 8.4))
    corner.corner(x, fig=fig, labels=[f"{a} deviation (deg)" for a in ANGLES],
                  truths=None if truths is None else np.degrees(np.asarray(truths, float)),
                  quantiles=(0.16, 0.5, 0.84), show_titles=False, label_kwargs={"fontsize": 10})
    axes = np.asarray(fig.axes).reshape(3, 3)
    for j, angle in enumerate(ANGLES):
        lo, mid, hi = np.percentile(x[:, j], [16, 50, 84])
        axes[j, j].set_title(f"{angle}: {mid:+.3f} deg\n-{mid - lo:.3f} / +{hi - mid:.3f} (16-84 %)", fontsize=9)
    if title:
        fig.suptitle(title, fontsize=11)
    fig.subplots_adjust(left=0.1, bottom=0.1, right=0.97, top=0.88 if title else 0.92, wspace=0.08, hspace=0.08)
    plt.close(fig)  # corner draws through pyplot: detach, so a notebook shows it only where displayed
    return fig


def plot_posterior_intervals(sol) -> Figure:
    """The posterior the solve sampled (``CameraResult.posterior``: per angle the mean and the central 68 % and
    95 % intervals) against the analytic first-order Gaussian (+-1 and +-1.96 sigma), both as deviations from
    the estimate (deg), one panel per camera."""
    cams = [c for c in sol.cameras.values() if c.posterior is not None]
    fig, axes = panel_grid(max(len(cams), 1), 3, 4.4, 2.9)
    for ax, cam in zip(axes, cams):
        post, sigma = cam.posterior, cam.uncertainty.sigma_deg if cam.uncertainty else {}
        for j, (angle, est) in enumerate(zip(ANGLES, cam.ypr_deg)):
            y = 2 - j
            lo68, hi68 = (np.asarray(post[angle]["ci68"], float) - est)
            lo95, hi95 = (np.asarray(post[angle]["ci95"], float) - est)
            ax.plot([lo95, hi95], [y + 0.12] * 2, color=f"C{j}", lw=1.2)
            ax.plot([lo68, hi68], [y + 0.12] * 2, color=f"C{j}", lw=4, solid_capstyle="butt",
                    label="posterior 68 / 95 %" if j == 0 else None)
            ax.plot([post[angle]["mean"] - est], [y + 0.12], "o", color="k", ms=3.5,
                    label="posterior mean" if j == 0 else None)
            s = sigma.get(angle)
            if s is not None and np.isfinite(s):
                ax.plot([-1.96 * s, 1.96 * s], [y - 0.12] * 2, color="0.55", lw=1.2)
                ax.plot([-s, s], [y - 0.12] * 2, color="0.55", lw=4, solid_capstyle="butt",
                        label="analytic +-1 / +-1.96 sigma" if j == 0 else None)
        ax.axvline(0.0, color="k", lw=0.6, ls=":")
        ax.set_yticks([2, 1, 0], list(ANGLES))
        ax.set_ylim(-0.6, 2.6)
        ax.set(xlabel="deviation from the estimate (deg)",
               title=f"{cam.id}: {post.get('n_steps', '?')} steps x {post.get('n_walkers', '?')} walkers")
        ax.title.set_fontsize(9)
        ax.grid(alpha=0.3, axis="x")
    if cams:
        fig.legend(*axes[0].get_legend_handles_labels(), loc="outside lower center", ncol=3, fontsize=8)
    fig.suptitle("Posterior (emcee, from the solve) against the analytic first-order 1-sigma", fontsize=10)
    return fig
