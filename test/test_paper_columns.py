"""The paper's figures only beside the paper's own study (study/paper.py): every parameter
of the manipulator's file but the numerics, over its window; beside anything else the
columns stay empty and the parameters that differ are named, in analyze and compare."""
from __future__ import annotations

from pathlib import Path

from rpr_flex_ros.model import params
from rpr_flex_ros.study import analysis, paper
from rpr_flex_ros.study.report import table

BAGS = Path(__file__).resolve().parents[1] / "bags"


def test_the_papers_own_study_has_its_figures():
    for name in paper.PAPER:
        m = params.load(name)
        assert paper.differences(name, m, m.study.window) == []
        assert paper.paper_figures(name, m, m.study.window) == paper.PAPER[name]
    # the numerics are not the study: another tolerance computes the same run
    m = params.load("3rpr", {"solver.rtol": 1e-8, "solver.atol": 1e-10})
    assert paper.paper_figures("3rpr", m, 0.1) == paper.PAPER["3rpr"]


def test_another_parameter_empties_the_columns_and_is_named():
    m = params.load("2rpr", {"link.diameter": 0.009, "model.damping_ratio": 0.01})
    differs = paper.differences("2rpr", m, 0.1)
    assert differs == ["link.diameter = 0.009 (the paper's 0.0101579473)",
                       "model.damping_ratio = 0.01 (the paper's 0.0)"]
    assert paper.paper_figures("2rpr", m, 0.1) == {}
    assert paper.differences("2rpr", params.load("2rpr"), 0.05) == [
        "window = 0.05 s (the paper's 0.1 s)"]
    assert paper.differences("3rpr_prismatic", params.load("3rpr_prismatic"), 0.1) == [
        "manipulator 3rpr_prismatic (the paper's: 1rpr, 2rpr, 3rpr)"]
    row = paper.beside_paper({"max_deviation_mm": 1.0}, {}, differs)
    assert row["paper_max_deviation_mm"] is None and row["paper_differs"] == differs
    text = table({"2rpr": row})
    assert "| 2rpr | 1.0000 | - |" in text
    assert text.endswith("No paper figures beside 2rpr: the paper's study differs in "
                         "link.diameter = 0.009 (the paper's 0.0101579473); "
                         "model.damping_ratio = 0.01 (the paper's 0.0).")


def test_analyze_puts_the_paper_beside_its_bag_and_not_beside_a_closed_loop():
    _, results = analysis.analyze([BAGS / "1rpr.mcap", BAGS / "closedloop" / "1rpr_pd.mcap"])
    # both bags are the 1-RPR's: each row names its file
    paper_run, loop = results["1rpr (1rpr.mcap)"], results["1rpr (1rpr_pd.mcap)"]
    assert paper_run["paper_max_deviation_mm"] == 8.474 and "paper_differs" not in paper_run
    assert loop["paper_max_deviation_mm"] is None
    assert "actuation.mode = 'effort' (the paper's 'prescribed')" in loop["paper_differs"]
