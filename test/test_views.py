"""The shipped views (rviz/pipeline.rviz, foxglove/pipeline.json; rpr_flex_ros/views.py):
they name only topics of the contract (topics.py) and frames of the URDF (model/frames.py),
and their copies for a namespace name that pipeline's topics and frames. rviz2 and Foxglove
cannot run here: these are checks of the files, not of what the programs draw."""
import json

import pytest
import yaml

from rpr_flex_ros import topics, views
from rpr_flex_ros.model import params
from rpr_flex_ros.model.frames import Frames, frame_prefix

CONTRACT = {t.name for t in topics.ALL + topics.DESCRIPTION_TOPICS}
KINDS = ("rviz", "foxglove")


def _own(names):
    """Topics of the contract a view names (a Foxglove user script's output is its own)."""
    return {n for n in names if not n.startswith(views.SCRIPT_TOPICS)}


@pytest.mark.parametrize("kind", KINDS)
def test_a_view_names_only_contract_topics_and_urdf_frames(kind):
    content = views.text(kind)
    named = views.topics_of(kind, content)
    assert _own(named) <= CONTRACT, _own(named) - CONTRACT
    assert {topics.ROBOT_DESCRIPTION.name, topics.MARKERS.name} <= named
    for name in params.NAMED:  # every manipulator's URDF has them
        assert views.frames_of(kind, content) <= set(Frames(params.load(name)).names)
    assert views.frames_of(kind, content) == {topics.BASE_FRAME}


def test_the_rviz_view_has_the_displays_and_a_fixed_frame_base():
    config = yaml.safe_load(views.text("rviz"))["Visualization Manager"]
    classes = {d["Class"].split("/")[-1] for d in config["Displays"]}
    assert {"RobotModel", "TF", "MarkerArray", "Grid"} <= classes
    assert config["Global Options"]["Fixed Frame"] == topics.BASE_FRAME


def test_the_foxglove_layout_plots_deviation_and_tip_deflection():
    layout = json.loads(views.text("foxglove"))
    panels = layout["configById"]
    assert any(key.startswith("3D!") for key in panels)
    plotted = {p["value"] for panel in panels.values() for p in panel.get("paths", ())}
    tips = {f"{topics.TIP_DEFLECTION.name}.position[{i}]" for i in range(3)}
    assert tips <= plotted  # one per link of the largest manipulator, 3-RPR
    (script,) = layout["userNodes"].values()
    assert 'export const output = "/studio_script/rpr/deviation"' in script["sourceCode"]
    assert "/studio_script/rpr/deviation.deviation_mm" in plotted
    # every panel the layout tree places exists
    def leaves(node):
        return [node] if isinstance(node, str) else leaves(node["first"]) + leaves(node["second"])
    assert sorted(leaves(layout["layout"])) == sorted(panels)


@pytest.mark.parametrize("kind", KINDS)
def test_the_namespaced_view_follows_the_namespace(kind):
    shipped = views.text(kind)
    content = views.view(kind, "/run1")
    assert views.topics_of(kind, content) == {
        n if n.startswith(views.SCRIPT_TOPICS) else "/run1" + n
        for n in views.topics_of(kind, shipped)}
    frames = set(Frames(params.load("3rpr"), frame_prefix("/run1")).names)
    assert views.frames_of(kind, content) == {"run1/base"} and "run1/base" in frames
    assert views.view(kind, "") == views.view(kind, "/") == shipped


def test_the_foxglove_script_pairs_the_namespaced_topics():
    (script,) = json.loads(views.view("foxglove", "run2"))["userNodes"].values()
    code = script["sourceCode"]
    assert '"/rpr/platform_pose"' not in code and code.count('"/run2/rpr/platform_pose"') >= 3
