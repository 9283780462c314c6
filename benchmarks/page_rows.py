"""The rows a benchmark gives the performance page (performance_page.py, `make bench`).

A benchmark run with --page-rows prints, after its own output, one line
`page-rows: [...]`: a JSON list of rows, each a figure of this run beside its baseline measured
in the same run, the target it is held to, and the command that measures it. The page
assembles them into one table per section; nothing else is parsed.
"""
from __future__ import annotations

import json

MARK = "page-rows: "


def row(section: str, figure: str, value: str, baseline: str = "", target: str = "",
        command: str = "") -> dict:
    """One figure: its value and baseline as printed (units included), its target."""
    return {"section": section, "figure": figure, "value": value, "baseline": baseline,
            "target": target, "command": command}


def tol(x: float) -> str:
    """A tolerance as written in the docs: 1e-6, 5e-8."""
    mantissa, exponent = f"{x:.0e}".split("e")
    return f"{mantissa}e{int(exponent)}"


def emit(rows: list[dict]) -> None:
    print(MARK + json.dumps(rows), flush=True)


def parse(stdout: str) -> list[dict]:
    """The rows of a benchmark's output (the last page-rows line), [] if it printed none."""
    lines = [line for line in stdout.splitlines() if line.startswith(MARK)]
    return json.loads(lines[-1][len(MARK):]) if lines else []
