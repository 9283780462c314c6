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


def time_figure(curves, ylabel: str, title: str, path: str, scale: float = 1.0):
    """One line per (label, t (s), y (SI)) against time in ms; y shown times `scale`."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7, 4))
    for label, t, y in curves:
        ax.plot(np.asarray(t) * 1e3, np.asarray(y) * scale, label=label, lw=1.4)
    ax.set_xlabel("t (ms)")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    save(fig, path)


def path_figure(paths, path: str):
    """Fig 10: desired (dashed) and actual end-effector path (mm), one panel per run of
    (label, desired xy (m), actual xy (m))."""
    plt = _pyplot()
    fig, axes = plt.subplots(1, len(paths), figsize=(4.2 * len(paths), 4.4), squeeze=False)
    for ax, (label, desired, actual) in zip(axes[0], paths):
        ax.plot(*(np.asarray(desired) * 1e3).T, "k--", lw=1.2, label="desired")
        ax.plot(*(np.asarray(actual) * 1e3).T, "tab:red", lw=1.2, label="actual")
        ax.set_aspect("equal")
        ax.set_xlabel("x (mm)")
        ax.set_ylabel("y (mm)")
        ax.set_title(label)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle("Fig 10: desired and actual end-effector paths")
    save(fig, path)
