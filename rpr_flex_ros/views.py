"""The shipped views (rviz/pipeline.rviz, foxglove/pipeline.json), as they are or rewritten
for a pipeline in a ROS namespace: its topics under the namespace, its frames with the
namespace's prefix (model/frames.frame_prefix), so the view shows that pipeline's robot.

    python -m rpr_flex_ros.views {rviz,foxglove} [--namespace NS]   prints the view

`view(kind, namespace)` gives either; `topics_of` and `frames_of` list what a view names (test/test_views.py holds them to the
topic contract and the URDF's frames); the rewrites change exactly those entries.
"""
from __future__ import annotations

import argparse
import json
import re
import sys
from pathlib import Path

import yaml

from .model.frames import frame_prefix
from .model.params import config_dir

FILES = {"rviz": Path("rviz") / "pipeline.rviz", "foxglove": Path("foxglove") / "pipeline.json"}
SCRIPT_TOPICS = "/studio_script/"  # Foxglove's own topics: a user script's output
# RViz keys naming a frame (values in <> are RViz's own, e.g. <Fixed Frame>) and a topic
RVIZ_FRAMES = ("Fixed Frame", "Reference Frame", "Target Frame")
RVIZ_TOPICS = ("Topic", "Description Topic")
_SCRIPT_INPUTS = re.compile(r"(export const inputs = )(\[[^\]]*\])")


def path(kind: str) -> Path:
    """The shipped file: beside msg_config/ in the checkout or the install's share/."""
    return config_dir().parent / FILES[kind]


def text(kind: str) -> str:
    """The text of the shipped view file of kind (path)."""
    return path(kind).read_text(encoding="utf-8")


def _topic(name: str, ns: str) -> str:
    return name if name.startswith(SCRIPT_TOPICS) or not ns else f"/{ns}{name}"


def _frame(name: str, ns: str) -> str:
    return name if name.startswith("<") else frame_prefix(ns) + name


# ------------------------------------------------------------------ RViz (YAML)

def _walk_rviz(node, ns: str, topics: list, frames: list):
    """Rewrite (in place) and collect the topics and frames of an RViz config tree."""
    if isinstance(node, list):
        for item in node:
            _walk_rviz(item, ns, topics, frames)
    elif isinstance(node, dict):
        for key, value in node.items():
            if key in RVIZ_TOPICS and isinstance(value, dict) and "Value" in value:
                topics.append(value["Value"])
                value["Value"] = _topic(value["Value"], ns)
            elif key in RVIZ_FRAMES and isinstance(value, str):
                frames.append(value)
                node[key] = _frame(value, ns)
            else:
                _walk_rviz(value, ns, topics, frames)


# ------------------------------------------------------------------ Foxglove (JSON)

def _plot_topic(value: str) -> str:
    return value.split(".", 1)[0]


def _walk_foxglove(layout: dict, ns: str, topics: list, frames: list) -> None:
    for panel in layout["configById"].values():
        if "followTf" in panel:
            frames.append(panel["followTf"])
            panel["followTf"] = _frame(panel["followTf"], ns)
        for layer in panel.get("layers", {}).values():
            if "frameId" in layer:
                frames.append(layer["frameId"])
                layer["frameId"] = _frame(layer["frameId"], ns)
            if "topic" in layer:
                topics.append(layer["topic"])
                layer["topic"] = _topic(layer["topic"], ns)
            if "framePrefix" in layer:
                layer["framePrefix"] = frame_prefix(ns)
        if "topics" in panel:
            topics.extend(panel["topics"])
            panel["topics"] = {_topic(k, ns): v for k, v in panel["topics"].items()}
        if "topicPath" in panel:
            topics.append(_plot_topic(panel["topicPath"]))
            panel["topicPath"] = _topic(panel["topicPath"], ns)
        for p in panel.get("paths", ()):
            topics.append(_plot_topic(p["value"]))
            p["value"] = _topic(p["value"], ns)
    for script in layout.get("userNodes", {}).values():
        match = _SCRIPT_INPUTS.search(script["sourceCode"])
        names = json.loads(match.group(2))
        topics.extend(names)
        source = script["sourceCode"]
        for name in names:  # every mention: the inputs and the code that tells them apart
            source = source.replace(f'"{name}"', f'"{_topic(name, ns)}"')
        script["sourceCode"] = source


# ------------------------------------------------------------------ either

def _rviz_text(tree, ns: str) -> str:
    return (f"# rviz/pipeline.rviz for namespace /{ns} (python -m rpr_flex_ros.views)\n"
            + yaml.safe_dump(tree, sort_keys=False))


_FORMATS = {  # kind: (parse, write, walk)
    "rviz": (yaml.safe_load, _rviz_text, _walk_rviz),
    "foxglove": (json.loads, lambda tree, ns: json.dumps(tree, indent=2) + "\n",
                 _walk_foxglove),
}


def view(kind: str, namespace: str = "") -> str:
    """The view of kind (rviz, foxglove) for namespace ('' = as shipped)."""
    ns = namespace.strip("/")
    if not ns:
        return text(kind)
    parse, write, walk = _FORMATS[kind]
    tree = parse(text(kind))
    walk(tree, ns, [], [])
    return write(tree, ns)


def _named(kind: str, content: str) -> tuple[list, list]:
    """(topics, frames) the view (content of kind rviz or foxglove) names."""
    topics: list = []
    frames: list = []
    parse, _, walk = _FORMATS[kind]
    walk(parse(content), "", topics, frames)
    return topics, frames


def topics_of(kind: str, content: str) -> set[str]:
    """Every topic the view subscribes to."""
    return set(_named(kind, content)[0])


def frames_of(kind: str, content: str) -> set[str]:
    """Every frame the view names (RViz's own <...> ones left out)."""
    return {f for f in _named(kind, content)[1] if not f.startswith("<")}


def main(argv: list[str] | None = None) -> int:
    """Print the view file of kind for the pipeline in --namespace; exit code 0."""
    parser = argparse.ArgumentParser(prog="python -m rpr_flex_ros.views",
                                     description=__doc__.split("\n\n")[0])
    parser.add_argument("kind", choices=sorted(FILES))
    parser.add_argument("--namespace", default="", help="ROS namespace of the pipeline")
    args = parser.parse_args(argv)
    sys.stdout.write(view(args.kind, args.namespace))
    return 0


if __name__ == "__main__":
    sys.exit(main())
