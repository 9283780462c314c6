"""Report of a finished sweep: where the paper's ordering (3-RPR > 2-RPR > 1-RPR in deviation,
serial most accurate) holds and where it flips, with figures.

Points are matched across manipulators by their axis values (a "condition"). The ratio
parallel / serial of a deviation metric is > 1 where the serial arm tracks better (the
paper's finding) and < 1 where the parallel one does; a crossover is where it passes 1
between neighbouring grid values (linear interpolation). A failed point (e.g. a chain
leaves its stroke) has no ratio and is named as such.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .. import inputs, output
from ..study import plots
from ..errors import RprFlexError
from ..model import params
from .grid import CENTRE_KEY
from .store import flatten, read_table

METRIC = "max_deviation_mm"        # the paper's headline figure
ALSO = "mean_deviation_mm"
FREQUENCY = "first_natural_frequency_Hz"


def _hashable(value):
    return tuple(value) if isinstance(value, list) else value


class Sweep:
    """Rows of a finished sweep with its SPEC, indexed by condition and manipulator."""

    def __init__(self, directory: str | Path):
        self.dir = Path(directory)
        self.rows = read_table(self.dir).to_pylist()
        self.source = inputs.load_yaml(self.dir / "spec.yaml", "sweep SPEC copy", RprFlexError)
        if not isinstance(self.source, dict):
            raise RprFlexError(f"{self.dir / 'spec.yaml'}: expected a mapping at the top level")
        self.axes = list((self.source.get("axes") or {}))
        self.manipulators = list(dict.fromkeys(r["manipulator"] for r in self.rows))
        self.chains = {r["manipulator"]: len(r["chains"]) for r in self.rows}
        self.serial = [m for m in self.manipulators if self.chains[m] == 1]
        self.parallel = sorted((m for m in self.manipulators if self.chains[m] > 1),
                               key=lambda m: -self.chains[m])
        self.by = {(self.condition(r), r["manipulator"]): r for r in self.rows}
        self.conditions = list(dict.fromkeys(self.condition(r) for r in self.rows))
        self.scalar_axes = [k for k in self.axes
                            if all(isinstance(r[k], (int, float)) for r in self.rows)]
        self.nominal = {k: self._nominal(k) for k in self.axes}

    def condition(self, row) -> tuple:
        """The axis values of a row (hashable), i.e. its operating condition."""
        return tuple(_hashable(row[k]) for k in self.axes)

    def _nominal(self, key):
        """The axis value nearest the manipulators' own parameter (the paper's design), else
        the first value: other axes are held there in line plots and maps."""
        values = list(dict.fromkeys(_hashable(r[key]) for r in self.rows))
        own = self.own(key)
        if own is None:
            return values[0]
        return min(values, key=lambda v: float(np.linalg.norm(np.subtract(v, own))))

    def own(self, key):
        """The value of `key` in the first named manipulator's own parameters (None when the
        sweep has no named manipulator or the value is not numeric)."""
        name = next((m for m in self.manipulators if m in params.MANIPULATORS), None)
        if name is None:
            return None
        m = params.load(name, self.source.get("set") or {})
        own = m.trajectory.centre_xy if key == CENTRE_KEY else flatten(m.to_dict()).get(key)
        return own if isinstance(own, (int, float, tuple)) and not isinstance(own, bool) else None

    def value(self, cond, manipulator, metric=METRIC):
        """metric of manipulator at condition cond, None where that point failed."""
        row = self.by.get((cond, manipulator))
        return row[metric] if row and row["status"] == "ok" else None

    def ratio(self, cond, par, ser, metric=METRIC):
        """metric of parallel manipulator par over serial ser at cond, None if missing."""
        a, b = self.value(cond, par, metric), self.value(cond, ser, metric)
        return a / b if a is not None and b else None

    def line(self, key, held: dict | None = None) -> list[tuple]:
        """Conditions along axis `key`, the other axes at their nominal (or `held`) values,
        sorted by the value of `key`."""
        i = self.axes.index(key)
        held = {**self.nominal, **(held or {})}
        want = [j for j, k in enumerate(self.axes) if k != key]
        out = [c for c in self.conditions if all(c[j] == held[self.axes[j]] for j in want)]
        return sorted(out, key=lambda c: c[i])


def crossovers(x, y) -> list[float]:
    """x where y - 1 changes sign between neighbours with a value (linear interpolation)."""
    out = []
    for (x0, y0), (x1, y1) in zip(zip(x, y), zip(x[1:], y[1:])):
        if y0 is None or y1 is None or (y0 - 1) * (y1 - 1) > 0 or y0 == y1:
            continue
        out.append(x0 + (1 - y0) * (x1 - x0) / (y1 - y0))
    return out


def _fmt(key, value) -> str:
    if key == CENTRE_KEY:
        return "(" + ", ".join(f"{v * 1e3:.0f}" for v in value) + ") mm"
    return f"{value:g}"


def _describe(sw: Sweep, cond) -> str:
    return ", ".join(f"{k} = {_fmt(k, v)}" for k, v in zip(sw.axes, cond)) or "the one condition"


def _ordering(sw: Sweep) -> dict:
    """Counts of conditions where each parallel arm is worse (holds) / better (flips) than
    the serial one, and where the full paper ordering holds."""
    out = {}
    ser = sw.serial[0]
    for par in sw.parallel:
        r = [sw.ratio(c, par, ser) for c in sw.conditions]
        out[par] = {"holds": [c for c, v in zip(sw.conditions, r) if v is not None and v > 1],
                    "flips": [c for c, v in zip(sw.conditions, r) if v is not None and v <= 1],
                    "undecided": [c for c, v in zip(sw.conditions, r) if v is None]}
    ordered = sw.parallel + [ser]
    full = [c for c in sw.conditions
            if all(sw.value(c, m) is not None for m in ordered)
            and all(sw.value(c, a) > sw.value(c, b) for a, b in zip(ordered, ordered[1:]))]
    out["full"] = full
    return out


def _axis_label(key: str) -> str:
    unit = {"trajectory.frequency": "Hz", "trajectory.radius": "m", "platform.mass": "kg",
            "link.diameter": "m"}.get(key)
    return f"{key} ({unit})" if unit else key


def _main_line(sw: Sweep):
    """The axis that line plots and crossovers run along (the frequency when it is swept),
    its conditions with the other axes nominal, and their x values."""
    key = "trajectory.frequency" if "trajectory.frequency" in sw.scalar_axes else sw.scalar_axes[0]
    i = sw.axes.index(key)
    conds = sw.line(key)
    return key, conds, [c[i] for c in conds]


def _figures(sw: Sweep, target: Path) -> list[str]:
    files = []
    ser = sw.serial[0] if sw.serial else None
    if sw.scalar_axes:
        key, conds, x = _main_line(sw)
        series = {m: {metric: [sw.value(c, m, metric) for c in conds]
                      for metric in (METRIC, ALSO) if metric in sw.rows[0]}
                  for m in sw.manipulators}
        marks = {}
        if key == "trajectory.frequency" and FREQUENCY in sw.rows[0]:
            marks = {m: sw.by[(conds[0], m)][FREQUENCY] for m in sw.manipulators
                     if (conds[0], m) in sw.by}
        name = f"deviation_vs_{key.split('.')[-1]}.png"
        plots.sweep_lines_figure(x, series, marks, _axis_label(key), str(target / name))
        files.append(name)
        if ser and sw.parallel:
            ratios = {f"{p} / {ser}": [sw.ratio(c, p, ser) for c in conds] for p in sw.parallel}
            cross = {label: crossovers(x, r) for label, r in ratios.items()}
            name = f"ratio_vs_{key.split('.')[-1]}.png"
            plots.ratio_figure(x, ratios, cross, _axis_label(key), str(target / name))
            files.append(name)
        others = [k for k in sw.scalar_axes if k != key]
        if others and ser and sw.parallel:
            other = others[0]
            j = sw.axes.index(other)
            ys = sorted({c[j] for c in sw.conditions})
            grids = {}
            for p in sw.parallel:
                grid = np.full((len(ys), len(x)), np.nan)
                for a, yv in enumerate(ys):
                    for b, c in enumerate(sw.line(key, {other: yv})):
                        grid[a, b] = sw.ratio(c, p, ser) or np.nan
                grids[f"{p} / {ser}, {METRIC}"] = grid
            name = f"ratio_map_{key.split('.')[-1]}_{other.split('.')[-1]}.png"
            plots.ratio_heatmap_figure(x, ys, grids, _axis_label(key), _axis_label(other),
                                       str(target / name))
            files.append(name)
    if CENTRE_KEY in sw.axes:
        k = sw.axes.index(CENTRE_KEY)
        conds = [c for c in sw.conditions
                 if all(c[j] == sw.nominal[a] for j, a in enumerate(sw.axes) if a != CENTRE_KEY)]
        centres = np.array([c[k] for c in conds], float)
        panels = {f"{m}: {METRIC}": [sw.value(c, m) for c in conds] for m in sw.manipulators}
        ratios = {f"{p} / {ser}": [sw.ratio(c, p, ser) for c in conds]
                  for p in sw.parallel} if ser else {}
        outline = params.load(sw.manipulators[-1] if sw.manipulators[-1] in params.NAMED
                              else "3rpr", sw.source.get("set") or {})
        plots.workspace_accuracy_figure(centres, panels, ratios, outline,
                                        str(target / "workspace_accuracy.png"),
                                        highlight=sw.own(CENTRE_KEY))
        files.append("workspace_accuracy.png")
    return files


def _runs(directory: Path) -> list[dict]:
    path = directory / "runs.jsonl"
    if not path.exists():
        return []
    text = inputs.read_text(path, "sweep run log", RprFlexError, max_bytes=64 << 20)
    return [inputs.parse_json(line, f"{path} line {k}", RprFlexError)
            for k, line in enumerate(text.splitlines(), 1)]


def summary_markdown(sw: Sweep, figures: list[str]) -> str:
    """summary.md of the sweep: its SPEC, the counts, the figures."""
    src = sw.source
    ok = sum(r["status"] == "ok" for r in sw.rows)
    lines = [f"# Sweep `{src.get('name')}`", "", str(src.get("description") or "").strip(), "",
             f"- {len(sw.rows)} points: {', '.join(sw.manipulators)} x {len(sw.conditions)} "
             f"conditions over {', '.join(sw.axes) or 'no axis'}; {ok} ok, "
             f"{len(sw.rows) - ok} failed",
             f"- each point: {src['duration']:g} s simulated from rest at the trajectory start, "
             f"output at {src['rate']:g} Hz, metrics over 0..{src.get('window', src['duration']):g} s",
             f"- fixed overrides: {src.get('set') or 'none'}; other axes held at their nominal "
             f"values in line plots and maps: "
             + (", ".join(f"{k} = {_fmt(k, v)}" for k, v in sw.nominal.items()) or "none")]
    for run in _runs(sw.dir)[-3:]:
        lines.append(f"- run {run['finished']}: {run['computed']} points on {run['backend']} in "
                     f"{run['seconds']:.1f} s = {run['points_per_s']:.2f} simulations/s")
    lines += ["", "## Where the paper's ordering holds", ""]
    if not sw.serial or not sw.parallel:
        lines.append("The sweep has no serial/parallel pair to compare.")
    else:
        ser = sw.serial[0]
        order = _ordering(sw)
        paper = " > ".join(sw.parallel + [ser])
        lines.append(f"Paper (30 mm circle at 10 Hz): {paper} in {METRIC}, the serial arm most "
                     f"accurate. Over this sweep the full ordering {paper} holds at "
                     f"{len(order['full'])} of {len(sw.conditions)} conditions.")
        lines.append("")
        lines.append("| parallel / serial | serial better (holds) | parallel better (flips) | "
                     "undecided (a point failed) |")
        lines.append("|---|---|---|---|")
        for p in sw.parallel:
            o = order[p]
            lines.append(f"| {p} / {ser} | {len(o['holds'])} | {len(o['flips'])} | "
                         f"{len(o['undecided'])} |")
        lines.append("")
        for p in sw.parallel:
            ratios = [v for v in (sw.ratio(c, p, ser) for c in sw.conditions) if v is not None]
            if ratios:
                lo = min(sw.conditions, key=lambda c: sw.ratio(c, p, ser) or math.inf)
                hi = max(sw.conditions, key=lambda c: sw.ratio(c, p, ser) or -math.inf)
                lines.append(f"- {p} / {ser}: ratio from {min(ratios):.3f} ({_describe(sw, lo)}) "
                             f"to {max(ratios):.3f} ({_describe(sw, hi)})")
            flips = order[p]["flips"]
            if flips:
                shown = "; ".join(_describe(sw, c) for c in flips[:12])
                more = f"; and {len(flips) - 12} more" if len(flips) > 12 else ""
                lines.append(f"- **flips** ({p} tracks better than {ser}) at: {shown}{more}")
        if sw.scalar_axes:
            key, conds, x = _main_line(sw)
            for p in sw.parallel:
                cross = crossovers(x, [sw.ratio(c, p, ser) for c in conds])
                lines.append(f"- crossover of {p} / {ser} along {key} (other axes nominal): "
                             + (", ".join(f"{v:.4g}" for v in cross) if cross else "none"))
    failed = [r for r in sw.rows if r["status"] != "ok"]
    if failed:
        lines += ["", "## Failed points", ""]
        for m in sw.manipulators:
            mine = [r for r in failed if r["manipulator"] == m]
            if mine:
                lines.append(f"- {m}: {len(mine)} failed, first at {_describe(sw, sw.condition(mine[0]))}: "
                             f"{mine[0]['reason']}")
    if sw.scalar_axes and sw.serial:
        key, conds, x = _main_line(sw)
        lines += ["", f"## {METRIC} along {key} (other axes nominal)", "",
                  f"| {key} | " + " | ".join(sw.manipulators) + " |",
                  "|---|" + "---|" * len(sw.manipulators)]
        for c, xc in zip(conds, x):
            cells = [sw.value(c, m) for m in sw.manipulators]
            lines.append(f"| {xc:g} | " + " | ".join("failed" if v is None else f"{v:.3f}"
                                                     for v in cells) + " |")
    lines += ["", "## Figures", ""] + [f"![{f}]({f})" for f in figures]
    return "\n".join(lines) + "\n"


def write(directory: str | Path, target: str | Path) -> list[str]:
    """Figures and summary.md of the sweep in `directory`, written to `target`."""
    sw = Sweep(directory)
    target = output.make_dir(target)
    figures = _figures(sw, target)
    output.write_text(target / "summary.md", summary_markdown(sw, figures))
    return figures + ["summary.md"]
