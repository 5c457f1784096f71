"""Matplotlib charts of bench/charts.py's fronts: one PNG per study, log-log axes,
colour = kernel, marker = precision (or volume spacing), Pareto fronts as lines."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

COLORS = {"tent": "#7f7f7f", "ctmr": "#2ca02c", "bspln3": "#1f77b4", "bspln5": "#9467bd", "c4hexic": "#d62728"}
MARKERS = {"float": "o", "double": "s"}
TITLES = {"value": "value F(x)", "gradient": "gradient ∇F(x)", "hessian": "Hessian ∇⊗∇F(x)"}
GREYS = ("#000000", "#555555", "#999999")


def _legend_handles(ax, kernels, extra=()):
    from matplotlib.lines import Line2D
    h = [Line2D([], [], color=COLORS[k], marker="o", ls="", label=k) for k in kernels]
    h += [Line2D([], [], color="k", marker=m, ls="", mfc="none" if p == "double" else "k", label=p)
          for p, m in MARKERS.items()]
    return h + list(extra)


def _caption(fig, data: dict, what: str) -> None:
    fig.text(0.01, 0.005, f"{what}. Measured {data['date']} on {data['machine']}; CPU time (user+sys), "
             f"medians of {data['settings']['repeat']} runs.", fontsize=7.5, color="#444444")


def _point(ax, r, x, y, size=36):
    double = r["precision"] == "double"
    ax.scatter(r[x], r[y], s=size, marker=MARKERS[r["precision"]], zorder=3,
               facecolors="none" if double else COLORS[r["kernel"]], edgecolors=COLORS[r["kernel"]])


def plot_probes(data: dict, out: Path, pareto: Callable) -> Path:
    from matplotlib.lines import Line2D
    recs = data["probes"]
    ns = sorted({r["N"] for r in recs})
    fig, axes = plt.subplots(1, 3, figsize=(16.5, 5.4), sharey=True)
    for ax, order in zip(axes, TITLES):
        sub = [r for r in recs if r["order"] == order]
        for r in sub:
            _point(ax, r, "ns", "err")
        for i, n in enumerate(ns):
            f = pareto([r for r in sub if r["N"] == n], "ns", "err")
            ax.step([r["ns"] for r in f], [r["err"] for r in f], where="post", color=GREYS[i % 3], lw=1.4,
                    zorder=2)
            ax.annotate(f"{n}³", (f[-1]["ns"], f[-1]["err"]), xytext=(4, 0), textcoords="offset points",
                        fontsize=8, color=GREYS[i % 3], va="center")
        stars = sorted({r["kernel"] for r in sub if r.get("stand_in")})
        ax.set_title(TITLES[order] + (f"  (* {', '.join(stars)}: same pieces, declared C^k)" if stars else ""),
                     fontsize=10)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("CPU ns per probe (one thread)")
        ax.grid(True, which="both", alpha=0.25)
    axes[0].set_ylabel("relative RMS error against the analytic truth")
    fronts = [Line2D([], [], color=GREYS[i % 3], label=f"Pareto front, {n}³ volume") for i, n in enumerate(ns)]
    fig.legend(handles=_legend_handles(axes[0], COLORS, fronts), fontsize=8, loc="center right")
    fig.suptitle("Probe cost against accuracy: f = sin(3x+0.3) cos(2y−0.2) cos(2.5z+0.1) sampled on N³ "
                 "grids over [−1,1]³ (float32 samples)", fontsize=11)
    _caption(fig, data, "ns per probe: the empty-probe loop subtracted; tent*/ctmr* derivatives beyond "
             "their continuity use c1tent, c2tent, c2ctmr")
    fig.tight_layout(rect=(0, 0.02, 0.87, 0.96))
    path = out / "probes.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_render(data: dict, out: Path, pareto: Callable) -> Path:
    from matplotlib.lines import Line2D
    recs, st = data["render"], data["settings"]["render"]
    progs = sorted({r["program"] for r in recs}, key=["fig2", "ridge_line"].index)
    names = {"fig2": "Fig. 2 isosurface (fig2.diderot)",
             "ridge_line": "Sec. 4.1 ridge lines (sec41_ridge_line.diderot)"}
    fig, axes = plt.subplots(1, len(progs), figsize=(7.5 * len(progs), 6.4), squeeze=False)
    paper = st["paper"]
    for ax, p in zip(axes[0], progs):
        sub = [r for r in recs if r["program"] == p]
        for r in sub:
            _point(ax, r, "seconds", "err")
        f = pareto(sub, "seconds", "err")
        ax.step([r["seconds"] for r in f], [r["err"] for r in f], where="post", color="k", lw=1.4, zorder=2)
        listing = []
        for i, r in enumerate(f, 1):
            ax.annotate(str(i), (r["seconds"], r["err"]), xytext=(2, 3), textcoords="offset points", fontsize=7)
            listing.append(f"{i}: {r['kernel']}, {r['step']:g}, {r['precision']}, {r['err']:.3f}")
        ax.text(0.01, 0.01, "front (kernel, rayStep,\nprecision, error):\n" + "\n".join(listing),
                transform=ax.transAxes, ha="left", va="bottom", fontsize=6.5, family="monospace",
                bbox={"facecolor": "white", "alpha": 0.85, "edgecolor": "#cccccc"})
        for r in sub:
            if all(r[k] == v for k, v in paper.items()):
                ax.scatter(r["seconds"], r["err"], s=260, marker="*", facecolors="none", edgecolors="k",
                           zorder=4, lw=1.2)
        ax.axhline(data["render_floor"][p], color="#999999", ls="--", lw=1)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel(f"CPU render time (s, one thread, {st['res']}×{st['res']} image)")
        ax.set_ylabel("RMS rgba error against the reference (rgba in [0,1])")
        ax.set_title(names[p], fontsize=10)
        ax.grid(True, which="both", alpha=0.25)
    extra = [Line2D([], [], color="k", label="Pareto front (numbered)"),
             Line2D([], [], color="k", marker="*", mfc="none", ms=12, ls="",
                    label=f"as printed: {paper['kernel']}, float, rayStep {paper['step']:g}"),
             Line2D([], [], color="#999999", ls="--",
                    label=f"reference's own error (rayStep {st['ref_step']:g} vs {2 * st['ref_step']:g})")]
    kernels = [k for k in COLORS if any(r["kernel"] == k for r in recs)]
    fig.legend(handles=_legend_handles(axes[0][0], kernels, extra), fontsize=7.5, loc="lower center", ncol=5,
               bbox_to_anchor=(0.5, 0.03))
    fig.suptitle(f"Rendering cost against accuracy over kernel × rayStep ({', '.join(map(str, st['steps']))}) "
                 f"× precision; reference: c4hexic, --double, rayStep {st['ref_step']:g}; "
                 "data f = −d², d = distance to a circle (64×64×32)", fontsize=10)
    _caption(fig, data, "tent and ctmr enter as c2tent and c2ctmr")
    fig.tight_layout(rect=(0, 0.1, 1, 0.95))
    path = out / "render.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_particles(data: dict, out: Path, pareto: Callable) -> Path:
    from matplotlib.lines import Line2D
    recs = data["particles"]
    fig, ax = plt.subplots(figsize=(10, 5.6))
    hs = sorted({r["h"] for r in recs if r["method"] == "appB"})
    marks = dict(zip(hs, "o^sD"))
    for r in recs:
        if r["method"] == "appB":
            ax.scatter(r["seconds"], r["mean"], s=50, marker=marks[r["h"]], color=COLORS[r["kernel"]], zorder=3)
            ax.annotate(f"{r['points']}", (r["seconds"], r["mean"]), xytext=(4, -9), textcoords="offset points",
                        fontsize=7)
        else:
            ax.scatter(r["seconds"], r["mean"], s=70, marker="X", color="k", zorder=3)
            ax.annotate(f"marching cubes, h {r['h']:.3f}, {r['points']} vertices", (r["seconds"], r["mean"]),
                        xytext=(5, 4), textcoords="offset points", fontsize=7)
    f = pareto(recs, "seconds", "mean")
    ax.step([r["seconds"] for r in f], [r["mean"] for r in f], where="post", color="k", lw=1.4, zorder=2)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("CPU time to convergence (s, one thread)")
    ax.set_ylabel("mean distance to the true torus (world units; torus r = 0.3)")
    ax.grid(True, which="both", alpha=0.25)
    from matplotlib.lines import Line2D as L
    h = [L([], [], color=COLORS[k], marker="o", ls="", label=k) for k in COLORS
         if any(r["kernel"] == k for r in recs)]
    h += [L([], [], color="k", marker=marks[s], ls="", mfc="none", label=f"volume spacing {s:g}") for s in hs]
    h += [Line2D([], [], color="k", label="Pareto front (numbers: particles)")]
    ax.legend(handles=h, fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1))
    ax.set_title("Appendix B (--double) on the torus distance field: accuracy against time", fontsize=10)
    _caption(fig, data, "Marching cubes: scikit-image on the analytic field at an equal vertex count")
    fig.tight_layout(rect=(0, 0.03, 1, 1))
    path = out / "particles.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_all(data: dict, out: Path, pareto: Callable) -> list[Path]:
    plots = (("probes", plot_probes), ("render", plot_render), ("particles", plot_particles))
    return [fn(data, out, pareto) for key, fn in plots if data.get(key)]
