"""Figures (matplotlib, headless Agg backend): workspaces (Figs 4-5) and run plots."""
from __future__ import annotations

import numpy as np

from .errors import RprFlexError


def _pyplot():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def save(fig, path: str) -> None:
    try:
        fig.savefig(path, dpi=130, bbox_inches="tight")
    except OSError as exc:
        raise RprFlexError(f"cannot write {path}: {exc.strerror}") from None
    finally:
        _pyplot().close(fig)


def workspace_figure(manipulators, orientation: float, path: str, resolution: float = 0.002):
    """Sampled reachable region of each manipulator at phi_p (filled, mm), the paper's
    circles R1/R2 (R3) about each base joint (dashed), and the study circle."""
    from .model.kinematics import geometric_radii, workspace_grid
    from .model.trajectory import reference
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6.5, 6.5))
    colours = ["tab:blue", "tab:orange", "tab:green", "tab:red"]
    for k, m in enumerate(manipulators):
        xs, ys, exact, _ = workspace_grid(m, orientation, resolution)
        c = colours[k % len(colours)]
        ax.contourf(xs * 1e3, ys * 1e3, exact.astype(float), levels=[0.5, 1.5], colors=[c],
                    alpha=0.25)
        ax.contour(xs * 1e3, ys * 1e3, exact.astype(float), levels=[0.5], colors=[c])
        ax.plot([], [], color=c, label=f"{m.name} reachable at phi_p = {orientation:.3f} rad")
        radii = geometric_radii(m)
        inner = radii["R3"] if m.n == 1 else radii["R1"]
        for ch in m.chains:
            for rad in (inner, radii["R2"]):
                ax.add_patch(plt.Circle(np.array(ch.base_joint) * 1e3, rad * 1e3, fill=False,
                                        ls="--", lw=0.7, color=c))
            ax.plot(*(np.array(ch.base_joint) * 1e3), "k^")
    m = manipulators[0]
    t = np.linspace(0, 1, 200) / max(m.trajectory.frequency, 1e-9)
    path_xy = reference(m, t).pos[:, :2] * 1e3
    ax.plot(path_xy[:, 0], path_xy[:, 1], "k-", lw=2, label="study circle (Eq 22)")
    ax.set_aspect("equal")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.set_title("Reachable workspace (sampled) and the paper's circles (dashed)")
    ax.legend(loc="upper right", fontsize=7)
    ax.grid(alpha=0.3)
    save(fig, path)


def _nan(values) -> np.ndarray:
    return np.array([np.nan if v is None else v for v in values], float)


def sweep_lines_figure(x, series: dict, marks: dict, xlabel: str, path: str):
    """Deviation (mm, log) along one sweep axis per manipulator: max solid, mean dashed;
    failed points as crosses on the axis; first natural frequencies as dotted verticals."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7.5, 4.8))
    x = np.asarray(x, float)
    for k, (name, metrics) in enumerate(series.items()):
        c = f"C{k}"
        for metric, style in (("max_deviation_mm", "-o"), ("mean_deviation_mm", "--")):
            if metric in metrics:
                ax.plot(x, _nan(metrics[metric]), style, color=c, ms=3,
                        label=f"{name} {metric.split('_')[0]}")
        failed = x[np.isnan(_nan(metrics["max_deviation_mm"]))]
        ax.plot(failed, np.full(failed.shape, 0.02 + 0.03 * k), "x", color=c, ms=7,
                transform=ax.get_xaxis_transform(), clip_on=False,
                label=f"{name} failed" if failed.size else None)
        if name in marks:
            ax.axvline(marks[name], color=c, ls=":", lw=1)
            ax.text(marks[name], 0.98, f" f1 {name}", color=c, rotation=90, va="top",
                    fontsize=7, transform=ax.get_xaxis_transform())
    ax.set_yscale("log")
    ax.set_xlabel(xlabel)
    ax.set_ylabel("deviation |P - P_des| (mm)")
    ax.set_title("Tracking deviation along the sweep (x: point failed)")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7, ncol=2)
    save(fig, path)


def ratio_figure(x, ratios: dict, crossings: dict, xlabel: str, path: str):
    """Parallel / serial max deviation along one axis; > 1: serial better (the paper's
    ordering), < 1: parallel better; crossovers marked and labelled."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7.5, 4.5))
    for k, (label, r) in enumerate(ratios.items()):
        ax.plot(x, _nan(r), "-o", ms=3, color=f"C{k + 1}", label=label)
        for xc in crossings.get(label, []):
            ax.axvline(xc, color=f"C{k + 1}", ls="--", lw=1)
            ax.annotate(f"crossover {xc:.3g}", (xc, 1.0), xytext=(4, 8 + 12 * k),
                        textcoords="offset points", fontsize=8, color=f"C{k + 1}")
    ax.axhline(1.0, color="k", lw=1)
    ax.set_xlabel(xlabel)
    ax.set_ylabel("max deviation ratio parallel / serial")
    ax.set_title("> 1: serial tracks better (paper's ordering); < 1: it flips")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    save(fig, path)


def ratio_heatmap_figure(x, y, grids: dict, xlabel: str, ylabel: str, path: str):
    """Ratio maps over two axes on a log2 diverging scale centred at 1, the crossover
    (ratio = 1) drawn black; grey cells: a point failed."""
    plt = _pyplot()
    fig, axes = plt.subplots(1, len(grids), figsize=(5.6 * len(grids), 4.6), squeeze=False)
    logs = {k: np.log2(v) for k, v in grids.items()}
    span = max([np.nanmax(np.abs(v)) for v in logs.values() if np.isfinite(v).any()] + [0.1])
    for ax, (title, v) in zip(axes[0], logs.items()):
        ax.set_facecolor("0.8")
        mesh = ax.pcolormesh(x, y, v, cmap="RdBu_r", vmin=-span, vmax=span, shading="nearest")
        if np.nanmin(v) < 0 < np.nanmax(v):
            ax.contour(x, y, v, levels=[0.0], colors="k", linewidths=1.5)
        ax.set_xlabel(xlabel)
        ax.set_ylabel(ylabel)
        ax.set_title(f"{title}\nblack: ratio 1; red: serial better; grey: failed", fontsize=9)
        bar = fig.colorbar(mesh, ax=ax)
        ticks = bar.get_ticks()
        bar.set_ticks(ticks)
        bar.set_ticklabels([f"{2 ** t:.2g}" for t in ticks])
    save(fig, path)


def workspace_accuracy_figure(centres, panels: dict, ratios: dict, outline, path: str,
                              resolution: float = 0.002):
    """Accuracy map: each trajectory centre (mm) coloured by a manipulator's max deviation
    (mm, shared log scale) and by the parallel / serial ratio (log2, centred at 1), over the
    reachable workspace outline of `outline` at its trajectory orientation."""
    from matplotlib.colors import LogNorm
    from .model.kinematics import workspace_grid
    plt = _pyplot()
    count = len(panels) + len(ratios)
    fig, axes = plt.subplots(1, count, figsize=(4.6 * count, 4.4), squeeze=False)
    xs, ys, exact, _ = workspace_grid(outline, outline.trajectory.orientation, resolution)
    c = np.asarray(centres, float) * 1e3
    values = [v for vals in panels.values() for v in vals if v is not None]
    norm = LogNorm(min(values), max(values)) if values else None
    logs = {k: np.log2(_nan(v)) for k, v in ratios.items()}
    span = max([np.nanmax(np.abs(v)) for v in logs.values() if np.isfinite(v).any()] + [0.1])
    items = [(k, _nan(v), "viridis", norm) for k, v in panels.items()]
    items += [(k, v, "RdBu_r", None) for k, v in logs.items()]
    for ax, (title, v, cmap, nrm) in zip(axes[0], items):
        ax.contour(xs * 1e3, ys * 1e3, exact.astype(float), levels=[0.5], colors="0.4",
                   linewidths=0.8)
        bad = np.isnan(v)
        ax.scatter(c[bad, 0], c[bad, 1], marker="x", c="0.5", s=14)
        kw = {"norm": nrm} if nrm else {"vmin": -span, "vmax": span}
        sc = ax.scatter(c[~bad, 0], c[~bad, 1], c=v[~bad], cmap=cmap, marker="s", s=22, **kw)
        bar = fig.colorbar(sc, ax=ax, shrink=0.8)
        if nrm is None:
            ticks = bar.get_ticks()
            bar.set_ticks(ticks)
            bar.set_ticklabels([f"{2 ** t:.2g}" for t in ticks])
            title += " (ratio; red: serial better)"
        else:
            title += " (mm)"
        ax.set_title(title, fontsize=9)
        ax.set_aspect("equal")
        ax.set_xlabel("circle centre x (mm)")
        ax.set_ylabel("circle centre y (mm)")
    fig.suptitle(f"Accuracy across the workspace (outline: {outline.name} reachable; "
                 f"x: point failed)", fontsize=10)
    save(fig, path)
