"""Accuracy figures of one run, from plain arrays: the one definition that `compare`, the
bag analysis and the sweeps share (so their numbers agree by construction). The deviation
itself, |P - P_des|, is kinematics (model.kinematics.deviation)."""
from __future__ import annotations

import numpy as np


def window_mask(t: np.ndarray, window: float) -> np.ndarray:
    """The samples inside the window 0 <= t <= window (1e-9 s of rounding allowed)."""
    return t <= window + 1e-9


def time_average(t: np.ndarray, y: np.ndarray) -> float:
    """(1 / T) int_0^T y dt by the trapezoidal rule over the samples."""
    span = t[-1] - t[0]
    return float(np.trapezoid(y, t) / span) if span > 0 else float(y[0])


def run_metrics(t, deviation, tip_deflection, actuator, residual, window: float) -> dict:
    """Figures over 0 <= t <= window. deviation (m), tip_deflection (m, per link),
    actuator (force N, torque N m, platform torque N m), residual (m)."""
    t = np.asarray(t, float)
    keep = window_mask(t, window)
    dev = np.asarray(deviation, float)[keep]
    tips = np.abs(np.asarray(tip_deflection, float)[keep])
    act = np.abs(np.asarray(actuator, float)[keep])
    return {
        "max_deviation_mm": float(dev.max() * 1e3),
        "mean_deviation_mm": time_average(t[keep], dev) * 1e3,
        "rms_deviation_mm": float(np.sqrt(time_average(t[keep], dev ** 2)) * 1e3),
        "max_tip_deflection_mm": float(tips[:, 0].max() * 1e3),
        "max_tip_deflection_per_link_mm": [float(v) for v in tips.max(axis=0) * 1e3],
        "peak_actuator_force_N": float(act[:, 0].max()),
        "peak_actuator_torque_Nm": float(act[:, 1].max()),
        "peak_platform_torque_Nm": float(act[:, 2].max()),
        "max_constraint_residual_m": float(np.max(np.asarray(residual, float)[keep])),
        "window_s": float(window),
        "samples": int(keep.sum()),
    }


def closed_loop_metrics(t, deviation, tip_deflection, efforts: dict, window: float,
                        rest_time: float | None) -> dict:
    """Closed-loop figures. Over 0 <= t <= window: max, mean and RMS deviation (m -> mm),
    the largest |w_i(l)| of any link, the peak |u| of each actuated joint (efforts: name ->
    series, N or N m). With rest_time (the reference is at rest from then, a stop-and-hold),
    the residual vibration over the residual window rest_time <= t <= end of the run: RMS and
    peak deviation from the held pose, RMS and peak tip deflection (largest link)."""
    t = np.asarray(t, float)
    dev, tips = np.asarray(deviation, float), np.abs(np.asarray(tip_deflection, float))
    keep = window_mask(t, window)
    out = {"window_s": float(window), "samples": int(keep.sum()),
           "max_deviation_mm": float(dev[keep].max() * 1e3),
           "mean_deviation_mm": time_average(t[keep], dev[keep]) * 1e3,
           "rms_deviation_mm": float(np.sqrt(time_average(t[keep], dev[keep] ** 2)) * 1e3),
           "max_tip_deflection_mm": float(tips[keep].max() * 1e3),
           "peak_effort": {name: float(np.abs(np.asarray(u, float)[keep]).max())
                           for name, u in efforts.items()}}
    rest = t >= rest_time - 1e-9 if rest_time is not None else np.zeros(len(t), bool)
    if rest.sum() >= 2:
        tip_rest = tips[rest].max(axis=1)
        out.update({"residual_window_s": [float(t[rest][0]), float(t[rest][-1])],
                    "residual_rms_deviation_mm":
                        float(np.sqrt(time_average(t[rest], dev[rest] ** 2)) * 1e3),
                    "residual_peak_deviation_mm": float(dev[rest].max() * 1e3),
                    "residual_rms_tip_mm":
                        float(np.sqrt(time_average(t[rest], tip_rest ** 2)) * 1e3),
                    "residual_peak_tip_mm": float(tip_rest.max() * 1e3)})
    return out
