"""What the figures say (study/plots.py, study/analysis.py): Fig 7 and Fig 8 say why the
curves coincide only where they must (every run prescribes chain 1 on the same circle),
Fig 5 names every circle with the manipulators and base joints it belongs to, and the
closed-loop deviation goes on a log axis."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from rpr_flex_ros.model import params
from rpr_flex_ros.model.kinematics import geometric_radii
from rpr_flex_ros.study import analysis, plots

BAGS = Path(__file__).resolve().parents[1] / "bags"


def test_figs_7_and_8_say_why_the_three_curves_coincide_and_only_then():
    trio = [r for name in ("1rpr", "2rpr", "3rpr") for r in analysis.load(BAGS / f"{name}.mcap")]
    for joint, eq in (("rho_1", 23), ("theta_1", 24)):
        note = analysis._coincide(trio, joint, eq)
        assert f"identical for the 3 runs: each prescribes {joint} by Eq {eq}" in note
        # and they do coincide: chain 1's prescribed joint is the same in the three bags
        assert max(np.abs(r.joints[joint] - trio[0].joints[joint]).max() for r in trio) == 0.0
    loop = analysis.load(BAGS / "closedloop" / "1rpr_pd.mcap")
    assert analysis._coincide(trio[:1] + loop, "rho_1", 23) == ""  # a closed loop: its own
    assert analysis._coincide(trio[:1], "rho_1", 23) == ""         # one run: nothing to say


def test_fig_5_names_each_circle_with_every_manipulator_and_joint_it_belongs_to():
    ms = [params.load(name) for name in ("1rpr", "2rpr", "3rpr")]
    circles = plots.circles(ms)
    # A1: R3 (1-RPR), R1 (2-, 3-RPR), R2 (all three); A2 and A3: R1 and R2 each
    assert len(circles) == 7
    r2 = geometric_radii(ms[0])["R2"] * 1e3
    x, y = np.array(ms[0].chains[0].base_joint) * 1e3
    (owners,) = [v for (cx, cy, rad), v in circles.items()
                 if (cx, cy) == pytest.approx((x, y)) and rad == pytest.approx(r2)]
    assert [(name, who, i) for name, who, _, i in owners] == [
        ("R2", "1-RPR", 1), ("R2", "2-RPR", 1), ("R2", "3-RPR", 1)]


def test_the_closed_loop_deviation_is_drawn_on_a_log_axis(tmp_path, monkeypatch):
    axes = []
    real = plots.save

    def keep(fig, path):
        axes.append(fig.axes[0])
        real(fig, path)
    monkeypatch.setattr(plots, "save", keep)
    t = np.linspace(0.0, 0.1, 11)
    curves = [("1-RPR", t, 1e-3 * np.sin(20 * t) ** 2, "C0"), ("3-RPR prismatic", t,
                                                                1e-7 * (1 + t), "C3")]
    plots.panels_figure([("law pd", curves)], "|P - P_des| (mm)", str(tmp_path / "a.png"),
                        1e3, log=True)
    (ax,) = axes
    assert ax.get_yscale() == "log"
    low, high = ax.get_ylim()  # the flat prismatic curve (1e-4 mm) lies inside the axis
    assert low < 1e-4 < 1.0 < high and high / low == pytest.approx(2 * 10 ** plots.LOG_DECADES)
