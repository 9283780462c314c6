"""Write docs/performance.md from one run of the benchmarks on this machine (`make bench`).

    .venv/bin/python benchmarks/performance_page.py [--exudyn PYTHON] [--output PATH]
        [--only bench_solver bench_accuracy ...]

Runs each benchmark of BENCHES in turn with --page-rows (page_rows.py: the figures of that
run, each beside its baseline from the same run, its target and its command), notes the
machine and its load (`uptime` before and after each benchmark), and writes one current
table per section: no history (git keeps it). A benchmark that fails leaves a row saying so
and the page is still written. Speed figures are CPU time unless they say wall time.
"""
from __future__ import annotations

import argparse
import datetime
import os
import platform
import re
import subprocess
import sys
from pathlib import Path

from page_rows import parse, row

ROOT = Path(__file__).resolve().parents[1]
OUTPUT = ROOT / "docs" / "performance.md"
# (script, its arguments): the page's rows come from these, in this order
BENCHES = [
    ("bench_solver", ["--page-only"]),
    ("bench_accuracy", ["--manipulators", "3rpr", "--no-energy"]),
    ("bench_topics", ["--manipulator", "3rpr", "--duration", "5", "--factors", "0"]),
    ("bench_lockstep", ["--manipulators", "3rpr"]),
    ("bench_inprocess", []),
    ("bench_exprb", []),
    ("bench_sweep", []),
    ("bench_recorder", []),
]


def uptime() -> str:
    out = subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()
    return out or f"load average {os.getloadavg()}"


def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown CPU"


def commit() -> str:
    out = subprocess.run(["git", "-C", str(ROOT), "describe", "--always", "--dirty"],
                         capture_output=True, text=True)
    return out.stdout.strip() or "unknown"


def run(script: str, args: list[str], exudyn: str | None) -> tuple[list[dict], str, str]:
    """(rows, uptime before, uptime after) of one benchmark."""
    cmd = [sys.executable, str(ROOT / "benchmarks" / f"{script}.py"), *args, "--page-rows"]
    if exudyn and script == "bench_solver":
        cmd += ["--exudyn", exudyn]
    before = uptime()
    print(f"[{script}] {' '.join(cmd[1:])}", flush=True)
    done = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT)
    sys.stdout.write(done.stdout)
    rows = parse(done.stdout)
    if done.returncode != 0 or not rows:
        last = (done.stderr.strip().splitlines() or ["no rows printed"])[-1]
        last = re.sub(r"(?<![\w.])(/[\w.+-]+){2,}", "<path>", last)  # no path of this machine
        rows = [row(script, "not measured", f"exit {done.returncode}: {last}")]
    return rows, before, uptime()


def page(results: list[tuple[str, list[dict], str, str]]) -> str:
    when = datetime.datetime.now().astimezone().strftime("%Y-%m-%d %H:%M %Z")
    lines = [
        "# Performance",
        "",
        "One run of `make bench` on the machine described here; every figure stands beside "
        "its baseline measured in the same run. Speed figures are CPU time (robust to other "
        "work on the machine) unless they say wall time. Older figures are in git history.",
        "",
        f"- run: {when}, commit {commit()}",
        f"- machine: {os.cpu_count()} cores, {cpu_model()}, {platform.system()} "
        f"{platform.release()}, Python {platform.python_version()}",
        "",
    ]
    sections: dict[str, list[dict]] = {}
    for _, rows, _, _ in results:
        for r in rows:
            sections.setdefault(r["section"], []).append(r)
    for title, rows in sections.items():
        lines += [f"## {title}", "", "| figure | this run | baseline (same run) | target |",
                  "|---|---|---|---|"]
        lines += [f"| {r['figure']} | {r['value']} | {r['baseline'] or '-'} | "
                  f"{r['target'] or '-'} |" for r in rows]
        commands = list(dict.fromkeys(r["command"] for r in rows if r["command"]))
        lines += [""] + [f"    {c}" for c in commands] + [""] if commands else [""]
    lines += ["## Load during the run", "", "| benchmark | uptime before | uptime after |",
              "|---|---|---|"]
    lines += [f"| {script} | {before} | {after} |" for script, _, before, after in results]
    return "\n".join(lines) + "\n"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--exudyn", default=os.environ.get("EXUDYN_PYTHON"),
                    help="python interpreter with exudyn installed (the solver baseline)")
    ap.add_argument("--output", type=Path, default=OUTPUT)
    ap.add_argument("--only", nargs="+", choices=[b for b, _ in BENCHES],
                    help="run these benchmarks only")
    args = ap.parse_args()
    results = []
    for script, extra in BENCHES:
        if args.only and script not in args.only:
            continue
        rows, before, after = run(script, extra, args.exudyn)
        results.append((script, rows, before, after))
    args.output.parent.mkdir(parents=True, exist_ok=True)
    args.output.write_text(page(results))
    print(f"wrote {args.output}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
