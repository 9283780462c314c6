"""Figures (matplotlib, headless Agg backend): workspaces (Figs 4-5) and run plots."""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from .. import output

_MANIPULATOR = re.compile(r"^\s*([1-9])\s*-?\s*rpr", re.IGNORECASE)


def colour(label: str, fallback: int = 0) -> str:
    """One colour per manipulator in every figure: the n-RPR is C(n-1) (1-RPR blue, 2-RPR
    orange, 3-RPR green), whatever the order of the runs; a ratio 'A / B' takes A's. Other
    labels get C3, C4, ... by `fallback`."""
    match = _MANIPULATOR.match(str(label))
    return f"C{int(match.group(1)) - 1}" if match else f"C{3 + fallback}"


def _pyplot():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def save(fig, path: str) -> None:
    """Through output.open_output (atomic, never over a directory); format from the suffix."""
    try:
        with output.open_output(path, "wb") as fh:
            fig.savefig(fh, dpi=130, bbox_inches="tight", format=Path(path).suffix[1:] or "png")
    finally:
        _pyplot().close(fig)


def workspace_figure(manipulators, orientation: float, path: str, resolution: float = 0.002):
    """Sampled reachable region of each manipulator at phi_p (filled, mm), the paper's
    circles R1/R2 (R3) about each base joint (dashed), and the study circle."""
    from ..model.kinematics import workspace_grid
    from ..model.trajectory import reference
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6.5, 6.5))
    for k, m in enumerate(manipulators):
        xs, ys, exact, _ = workspace_grid(m, orientation, resolution)
        c = colour(m.name, k)
        ax.contourf(xs * 1e3, ys * 1e3, exact.astype(float), levels=[0.5, 1.5], colors=[c],
                    alpha=0.25)
        ax.contour(xs * 1e3, ys * 1e3, exact.astype(float), levels=[0.5], colors=[c])
        ax.plot([], [], color=c, label=f"{m.name} reachable at phi_p = {orientation:.3f} rad")
        for ch in m.chains:
            ax.plot(*(np.array(ch.base_joint) * 1e3), "k^")
    _label_circles(ax, circles(manipulators))
    m = manipulators[0]
    t = np.linspace(0, 1, 200) / max(m.trajectory.frequency, 1e-9)
    path_xy = reference(m, t).pos[:, :2] * 1e3
    ax.plot(path_xy[:, 0], path_xy[:, 1], "k-", lw=2, label="study circle (Eq 22)")
    ax.set_aspect("equal")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.set_title("Reachable workspace (sampled) and the paper's circles (dashed),\neach named "
                 "with the manipulators and base joints A_i it belongs to", fontsize=10)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.09), ncol=2, fontsize=7)
    ax.grid(alpha=0.3)
    save(fig, path)


def circles(manipulators) -> dict:
    """The paper's circles about each base joint A_i (R3 and R2 for the 1-RPR, R1 and R2
    otherwise), each once: {(x, y, radius) in mm: [(radius name, manipulator, colour, i)]},
    every manipulator and chain it belongs to (the manipulators share base joints)."""
    from ..model.kinematics import geometric_radii
    out = {}
    for k, m in enumerate(manipulators):
        radii = geometric_radii(m)
        inner = ("R3", radii["R3"]) if m.n == 1 else ("R1", radii["R1"])
        for i, ch in enumerate(m.chains, 1):
            for name, rad in (inner, ("R2", radii["R2"])):
                key = (*np.round(np.array(ch.base_joint) * 1e3, 6), round(rad * 1e3, 6))
                out.setdefault(key, []).append((name, m.name, colour(m.name, k), i))
    return out


def _label_circles(ax, circles: dict) -> None:
    """Each of the paper's circles once, dashed in the colour of the first manipulator it
    belongs to, labelled at its top with its radius name and every manipulator (and chain)
    it belongs to: the manipulators share base joints, so their circles coincide."""
    from matplotlib.patches import Circle
    for (cx, cy, rad), owners in circles.items():
        ax.add_patch(Circle((cx, cy), rad, fill=False, ls="--", lw=0.8, color=owners[0][2]))
        names = dict.fromkeys(f"{who} A{i}" for _, who, _, i in owners)
        ax.annotate(f"{owners[0][0]}: " + ", ".join(names), (cx, cy + rad), fontsize=6,
                    ha="center", va="bottom", color=owners[0][2])


def time_figure(curves, ylabel: str, title: str, path: str, scale: float = 1.0):
    """One line per (label, t (s), y (SI)) against time in ms; y shown times `scale`."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7, 4))
    for k, (label, t, y) in enumerate(curves):
        ax.plot(np.asarray(t) * 1e3, np.asarray(y) * scale, label=label, lw=1.4,
                color=colour(label, k))
    ax.set_xlabel("t (ms)")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    save(fig, path)


LOG_DECADES = 5  # a log axis shows this many decades below its largest value


def panels_figure(panels, ylabel: str, path: str, scale: float = 1.0, mark=None,
                  log: bool = False):
    """One panel per (title, curves) side by side, sharing y; curves are (label, t (s),
    y (SI), colour) against time in ms, y times `scale`; `mark` (s): a dotted vertical;
    log: y on a log axis over LOG_DECADES decades (a curve far below the others, flat at
    the bottom of a linear one, shows its shape; zeros are left out)."""
    plt = _pyplot()
    fig, axes = plt.subplots(1, len(panels), figsize=(6 * len(panels), 4), squeeze=False,
                             sharey=True, layout="constrained")
    top = 0.0
    for ax, (title, curves) in zip(axes[0], panels):
        for label, t, y, c in curves:
            y = np.asarray(y, float) * scale
            top = max(top, float(np.nanmax(np.abs(y), initial=0.0)))
            ax.plot(np.asarray(t) * 1e3, np.where(y > 0, y, np.nan) if log else y,
                    label=label, lw=1.1, color=c)
        if mark is not None:
            ax.axvline(mark * 1e3, color="k", ls=":", lw=1, label="reference at rest")
        ax.set_xlabel("t (ms)")
        ax.set_title(title)
        ax.grid(alpha=0.3, which="both" if log else "major")
        ax.legend(fontsize=7)
    if log and top > 0:
        axes[0][0].set_yscale("log")
        axes[0][0].set_ylim(top * 10.0 ** -LOG_DECADES, top * 2)
    axes[0][0].set_ylabel(ylabel + (" (log)" if log else ""))
    save(fig, path)


def path_figure(paths, path: str, title: str = "Fig 10: desired and actual end-effector paths"):
    """Fig 10: desired (dashed) and actual end-effector path (mm), one panel per run of
    (label, desired xy (m), actual xy (m))."""
    plt = _pyplot()
    fig, axes = plt.subplots(1, len(paths), figsize=(4.4 * len(paths), 4.6), squeeze=False,
                             layout="constrained")  # room for every panel's y-label
    for k, (ax, (label, desired, actual)) in enumerate(zip(axes[0], paths)):
        ax.plot(*(np.asarray(desired) * 1e3).T, "k--", lw=1.2, label="desired")
        ax.plot(*(np.asarray(actual) * 1e3).T, color=colour(label, k), lw=1.2, label="actual")
        ax.set_aspect("equal")
        ax.set_xlabel("x (mm)")
        ax.set_ylabel("y (mm)")
        ax.set_title(label)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle(title)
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
        c = colour(name, k)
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
    count = 0  # crossover labels are stacked so that close ones stay readable
    for k, (label, r) in enumerate(ratios.items()):
        c = colour(label, k)
        ax.plot(x, _nan(r), "-o", ms=3, color=c, label=label)
        for xc in crossings.get(label, []):
            ax.axvline(xc, color=c, ls="--", lw=1)
            ax.annotate(f"crossover {xc:.4g}", (xc, 1.0), xytext=(4, 8 + 12 * count),
                        textcoords="offset points", fontsize=8, color=c)
            count += 1
    ax.axhline(1.0, color="k", lw=1)
    ax.set_xlabel(xlabel)
    ax.set_ylabel("max deviation ratio parallel / serial")
    ax.set_title("> 1: serial tracks better (paper's ordering); < 1: it flips")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    save(fig, path)


def _ratio_norm(arrays):
    """Diverging colour scale with white at ratio 1 (red > 1: serial better)."""
    from matplotlib.colors import TwoSlopeNorm
    values = np.concatenate([np.ravel(a) for a in arrays] + [np.array([1.0])])
    values = values[np.isfinite(values)]
    return TwoSlopeNorm(1.0, min(values.min(), 1 - 1e-3), max(values.max(), 1 + 1e-3))


def _cell_edges(centres) -> np.ndarray:
    """Edges of the 'nearest' cells around sorted centres (half a step beyond the ends)."""
    c = np.asarray(centres, float)
    if len(c) == 1:
        return np.array([c[0] - 0.5, c[0] + 0.5])
    mid = 0.5 * (c[1:] + c[:-1])
    return np.concatenate([[2 * c[0] - mid[0]], mid, [2 * c[-1] - mid[-1]]])


def crossover_segments(x, y, v, level: float = 1.0) -> list:
    """The outline of the cells below `level` (ratio < 1: the ordering flipped), on every
    side where the neighbour is not below (above, failed, or the map's edge): visible even
    for a single cell, where a contour of the centres shrinks to a dot. Returns the edges as
    [((x0, y0), (x1, y1)), ...]."""
    v = np.asarray(v, float)
    xe, ye = _cell_edges(x), _cell_edges(y)
    below = np.pad(v < level, 1)  # NaN < level is False; the pad is the outside
    segments = []
    flip = below[1:-1, 1:] != below[1:-1, :-1]
    for i, j in zip(*np.nonzero(flip)):  # left edge of column j of row i
        segments.append(((xe[j], ye[i]), (xe[j], ye[i + 1])))
    flip = below[1:, 1:-1] != below[:-1, 1:-1]
    for i, j in zip(*np.nonzero(flip)):  # lower edge of row i of column j
        segments.append(((xe[j], ye[i]), (xe[j + 1], ye[i])))
    return segments


def ratio_heatmap_figure(x, y, grids: dict, xlabel: str, ylabel: str, path: str):
    """Ratio maps over two axes, white at 1, the cells below 1 (the ordering flipped)
    outlined black; grey cells: a point failed."""
    from matplotlib.collections import LineCollection
    plt = _pyplot()
    fig, axes = plt.subplots(1, len(grids), figsize=(5.6 * len(grids), 4.6), squeeze=False,
                             layout="constrained")
    norm = _ratio_norm(grids.values())
    for ax, (title, v) in zip(axes[0], grids.items()):
        ax.set_facecolor("0.8")
        mesh = ax.pcolormesh(x, y, v, cmap="RdBu_r", norm=norm, shading="nearest")
        ax.add_collection(LineCollection(crossover_segments(x, y, v), colors="k",
                                         linewidths=2.0))
        ax.set_xlabel(xlabel)
        ax.set_ylabel(ylabel)
        ax.set_title(f"{title}\nblack outline: ratio < 1; red: serial better; grey: failed", fontsize=9)
        fig.colorbar(mesh, ax=ax, label="ratio parallel / serial")
    save(fig, path)


def workspace_accuracy_figure(centres, panels: dict, ratios: dict, outline, path: str,
                              highlight=None, resolution: float = 0.002):
    """Accuracy map: each trajectory centre (mm) coloured by a manipulator's max deviation
    (mm, one scale, top row) and by the parallel / serial ratio (white at 1, bottom row),
    over the reachable workspace outline of `outline` at its trajectory orientation; a star
    marks the `highlight` centre (m), e.g. the paper's."""
    from matplotlib.colors import Normalize
    from ..model.kinematics import workspace_grid
    plt = _pyplot()
    cols = max(len(panels), len(ratios))
    fig, axes = plt.subplots(2 if ratios else 1, cols, figsize=(5.4 * cols, 8.8 if ratios else 4.6),
                             squeeze=False, layout="constrained")  # colour bars beside their axes
    fig.get_layout_engine().set(wspace=0.06)  # and a gap before the next panel's y-label
    xs, ys, exact, _ = workspace_grid(outline, outline.trajectory.orientation, resolution)
    c = np.asarray(centres, float) * 1e3
    values = np.concatenate([_nan(v) for v in panels.values()])
    rows = [[(k, _nan(v), "viridis", Normalize(np.nanmin(values), np.nanmax(values)), "mm")
             for k, v in panels.items()]]
    if ratios:
        norm = _ratio_norm([_nan(v) for v in ratios.values()])
        rows.append([(f"{k} (red: serial better)", _nan(v), "RdBu_r", norm, "ratio")
                     for k, v in ratios.items()])
    for row_axes, items in zip(axes, rows):
        for ax in row_axes[len(items):]:
            ax.set_visible(False)
        for ax, (title, v, cmap, norm, unit) in zip(row_axes, items):
            ax.contour(xs * 1e3, ys * 1e3, exact.astype(float), levels=[0.5], colors="0.4",
                       linewidths=0.8)
            bad = np.isnan(v)
            ax.scatter(c[bad, 0], c[bad, 1], marker="x", c="0.3", s=16)
            sc = ax.scatter(c[~bad, 0], c[~bad, 1], c=v[~bad], cmap=cmap, norm=norm,
                            marker="s", s=28)
            if highlight is not None:
                ax.plot(highlight[0] * 1e3, highlight[1] * 1e3, "*", color="w", mec="k", ms=12,
                        label="paper's centre")
                ax.legend(loc="lower right", fontsize=7)
            fig.colorbar(sc, ax=ax, shrink=0.8, label=unit)
            ax.set_title(title, fontsize=9)
            ax.set_aspect("equal")
            ax.set_xlim(c[:, 0].min() - 45, c[:, 0].max() + 45)
            ax.set_ylim(c[:, 1].min() - 45, c[:, 1].max() + 45)
            ax.set_xlabel("circle centre x (mm)")
            ax.set_ylabel("circle centre y (mm)")
    fig.suptitle(f"Accuracy across the workspace (grey outline: {outline.name} reachable "
                 f"positions; x: point failed)", fontsize=10)
    save(fig, path)
