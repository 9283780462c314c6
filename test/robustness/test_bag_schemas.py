"""Issue 17, class 3: a bag never chooses what the program imports, and a schema that lies
is refused. Every reader of messages (analyze, replay) goes through bag.reader.Bag, which
checks each topic it reads with bag.schema.check before decoding or importing: a
well-formed pkg/msg/Name of a message package of the topic contract (or of replay's
--allow-package), whose definition lays out the installed type's fields, one type per
topic. bag check and recovery import nothing and copy every channel as it is."""
import json
import subprocess
import sys

import pytest
from cli_child import assert_refused, rpr_flex
from mcap.reader import make_reader

import hostile_bags
from rpr_flex_ros import topics
from rpr_flex_ros.bag import schema
from rpr_flex_ros.bag.reader import Bag
from rpr_flex_ros.errors import BagError

NS = hostile_bags.NS
POSE, REF = topics.PLATFORM_POSE, topics.REFERENCE_POSE


def _poses(n: int = 101, index: int = 0, step: int = NS // 100):
    return [(index, k * step, hostile_bags.pose(k * step, 0.01 * k)) for k in range(n)]


def _named(path, type_name, definition="int32 x\n"):
    """A bag whose /rpr/platform_pose (and /rpr/reference_pose) have schema `type_name`."""
    hostile_bags.write(path, [(POSE.name, type_name, definition),
                              (REF.name, type_name, definition)],
                       _poses() + _poses(index=1))
    return path


NAMES = {
    # the four, then further ones: each must be refused before any import
    "std_msgs/String": "is not a message type pkg/msg/Name",
    "x": "is not a message type pkg/msg/Name",
    "a/b/c/d": "is not a message type pkg/msg/Name",
    "this/msg/Zen": "package this is not one of the message packages allowed",
    "antigravity/msg/Fly": "package antigravity is not one of",
    "os/msg/Path": "package os is not one of",
    "rpr_flex_ros/msg/Plugin": "package rpr_flex_ros is not one of",
    "../../etc/msg/Passwd": "is not a message type",
    "sensor_msgs/msg/../../x": "is not a message type",
    "sensor_msgs/srv/SetCameraInfo": "is not a message type",
    "Sensor_msgs/msg/JointState": "is not a message type",
    "sensor_msgs/msg/jointState": "is not a message type",
    "sensor_msgs/msg/JointState/": "is not a message type",
    " sensor_msgs/msg/JointState": "is not a message type",
    "sensor_msgs/msg/Joint State": "is not a message type",
    "sensor_msgs/msg/Jöint": "is not a message type",
    "sensor_msgs.msg/JointState": "is not a message type",
    "a" * 5000 + "/msg/X": "package aaaa",
    "sensor_msgs/msg/NoSuchType": "NoSuchType.msg not found",
}

# modules a hostile bag could name; none may be imported by any reader of a bag
NAMED_MODULES = ("this", "antigravity", "os.msg", "rpr_flex_ros.msg", "sensor_msgs.srv")


@pytest.mark.parametrize("name", NAMES)
def test_a_schema_name_is_refused_before_any_import(tmp_path, name):
    path = _named(tmp_path / "named.mcap", name)
    p = rpr_flex("replay", path)
    assert_refused(p, str(path), NAMES[name])
    assert "Zen of Python" not in p.stdout + p.stderr


def _imports_after(*args) -> list[str]:
    """The NAMED_MODULES a CLI command imported, run in a fresh interpreter."""
    code = ("import sys; from rpr_flex_ros import cli; code = cli.main(sys.argv[1:]); "
            f"print('IMPORTED', [m for m in {NAMED_MODULES!r} if m in sys.modules]); "
            "sys.exit(code)")
    p = subprocess.run([sys.executable, "-c", code, *map(str, args)], capture_output=True,
                       text=True, timeout=120)
    line = next(x for x in p.stdout.splitlines() if x.startswith("IMPORTED"))
    return eval(line[len("IMPORTED "):])


@pytest.mark.parametrize("name", ["this/msg/Zen", "antigravity/msg/Fly", "os/msg/Path"])
def test_no_reader_imports_a_module_a_bag_names(tmp_path, name):
    path = _named(tmp_path / "named.mcap", name)
    for args in (("replay", path), ("analyze", path), ("bag", "check", path, "--no-recover"),
                 ("bag", "check", path, "--format", "json", "--no-recover")):
        assert _imports_after(*args) == [], args


def test_allow_package_names_a_package_not_a_path(tmp_path):
    # --allow-package lets a type of another installed package through (it is then
    # checked like the contract's); a name that is no package is refused
    path = _named(tmp_path / "named.mcap", "this/msg/Zen")
    assert_refused(rpr_flex("replay", path, "--allow-package", "../this"),
                   "--allow-package", "../this")
    p = rpr_flex("replay", path, "--allow-package", "this")
    assert_refused(p, "this/msg/Zen.msg not found")
    assert "Zen of Python" not in p.stdout + p.stderr


def _installed(type_name):
    return schema.definition(type_name)


def _strip_comments(text):
    """The definition as a writer that drops comments and blank lines writes it."""
    return "\n".join(line.split("#", 1)[0].rstrip() for line in text.splitlines()
                     if line.split("#", 1)[0].strip())


DEFINITIONS = {
    # name -> (definition of geometry_msgs/msg/PoseStamped, words of the refusal; None: read)
    "the issue's: int32 x": ("int32 x\n", "gives geometry_msgs/PoseStamped 'int32 x'"),
    "empty": ("", "'no fields'"),
    "pose before header": (
        _installed(POSE.type).replace("std_msgs/Header header\nPose pose",
                                      "Pose pose\nstd_msgs/Header header", 1),
        "geometry_msgs/PoseStamped"),
    "a float32 coordinate": (_installed(POSE.type).replace("float64 x", "float32 x", 1),
                             "float32 x"),
    "an array coordinate": (_installed(POSE.type).replace("float64 x", "float64[] x", 1),
                            "float64[] x"),
    "a renamed field": (_installed(POSE.type).replace("float64 w", "float64 v", 1),
                        "float64 v"),
    "no MSG: sections (root only)": (schema.msg_text("geometry_msgs", "PoseStamped"),
                                     "nothing"),
    "an extra MSG: section": (_installed(POSE.type) + f"\n{schema.SEPARATOR}\nMSG: "
                              "std_msgs/String\nstring data\n", "std_msgs/String"),
    "a section without MSG:": (_installed(POSE.type) + f"\n{schema.SEPARATOR}\nint8 a\n",
                               "does not start with MSG"),
    "a section of a path": (_installed(POSE.type) + f"\n{schema.SEPARATOR}\nMSG: ../x/y\n",
                            "expected pkg/msg/Type"),
    # the same layout written otherwise (mcap_ros2's parser fails on the last two, so the
    # installed definition decodes): read
    "a blank line before MSG:": (_installed(POSE.type).replace("\nMSG: ", "\n\nMSG: "),
                                 None),
    "spaces after MSG: names": (_installed(POSE.type).replace("MSG: geometry_msgs/Pose",
                                                              "MSG: geometry_msgs/Pose  "), None),
    "indented fields": (_installed(POSE.type).replace("float64 x", "   float64 x"), None),
    "comments and blank lines stripped": (_strip_comments(_installed(POSE.type)), None),
    "MSG: sections as pkg/msg/Type": (
        _installed(POSE.type).replace("MSG: geometry_msgs/", "MSG: geometry_msgs/msg/"), None),
}


@pytest.mark.parametrize("case", DEFINITIONS)
def test_a_definition_that_is_not_the_installed_one_is_refused(tmp_path, case, offline_1rpr):
    definition, words = DEFINITIONS[case]
    path = tmp_path / "defined.mcap"
    hostile_bags.write(path, [(POSE.name, POSE.type, definition), (REF.name, REF.type, None)],
                       _poses() + _poses(index=1))
    if words is None:
        with Bag(path) as bag:
            assert len(list(bag.decoded([POSE.name]))) == 101
        return
    assert_refused(rpr_flex("analyze", path), str(path), POSE.name, words)
    assert_refused(rpr_flex("replay", path), str(path), POSE.name, words)


def test_a_definition_that_is_not_utf8_is_refused(tmp_path):
    path = tmp_path / "latin.mcap"
    hostile_bags.write(path, [(POSE.name, POSE.type, b"float64 \xff")], _poses())
    with Bag(path) as bag, pytest.raises(BagError, match="not UTF-8"):
        list(bag.raw())


def _two_types(path):
    """/rpr/platform_pose recorded as std_msgs/String (3 messages) and as PoseStamped (101),
    String registered first; /rpr/reference_pose 101 poses."""
    from rclpy.serialization import serialize_message
    from std_msgs.msg import String
    words = [(0, k * NS, serialize_message(String(data=f"note {k}"))) for k in range(3)]
    hostile_bags.write(path, [(POSE.name, "std_msgs/msg/String", None),
                              (POSE.name, POSE.type, None), (REF.name, REF.type, None)],
                       words + _poses(index=1) + _poses(index=2), chunk_size=2048)


def _by_channel(path) -> dict[tuple[str, str], list[bytes]]:
    with open(path, "rb") as f:
        out = {}
        for sch, ch, msg in make_reader(f).iter_messages():
            out.setdefault((ch.topic, sch.name), []).append(msg.data)
        return out


def test_recovery_keeps_each_message_on_its_channel(tmp_path):
    # the issue's: a truncated bag with PoseStamped and String on one topic; recovery filed
    # all 101 poses under the String channel
    whole, cut = tmp_path / "whole.mcap", tmp_path / "cut.mcap"
    _two_types(whole)
    cut.write_bytes(whole.read_bytes()[:int(whole.stat().st_size * 0.8)])
    p = rpr_flex("bag", "check", cut, "-o", tmp_path / "r.mcap")
    assert p.returncode == 0, p.stderr
    kept, before = _by_channel(tmp_path / "r.mcap"), _by_channel(whole)
    assert set(kept) == set(before)
    for key, data in kept.items():  # each message on its own channel, in order, a prefix
        assert data == before[key][:len(data)], key
    assert len(kept[POSE.name, "std_msgs/msg/String"]) == 3
    assert len(kept[POSE.name, POSE.type]) > 50


def test_a_topic_of_two_types_is_named_not_absorbed(tmp_path):
    path = tmp_path / "two.mcap"
    _two_types(path)
    for args in (("analyze", path), ("replay", path)):
        assert_refused(rpr_flex(*args), str(path), POSE.name, "two types",
                       "std_msgs/msg/String", POSE.type)
    p = rpr_flex("bag", "check", path, "--format", "json", "--no-recover")
    shown = json.loads(p.stdout)["topics"][POSE.name]
    assert shown["messages"] == 104 and "std_msgs/msg/String" in shown["type"] \
        and POSE.type in shown["type"]


@pytest.mark.parametrize("law", ["this", "antigravity:Fly"])
def test_a_control_record_naming_a_module_imports_nothing(tmp_path, law):
    # a closed loop's bag names its law; analysis reports it as recorded text, it never
    # loads a controller (plugin or built-in) by that name
    from pathlib import Path
    from rpr_flex_ros.bag.writer import CONTROL_RECORD
    source = Path(__file__).parents[2] / "bags" / "closedloop" / "1rpr_pd.mcap"
    if not source.exists():
        pytest.skip("bags/closedloop/1rpr_pd.mcap is not in this checkout")
    path = tmp_path / "law.mcap"
    hostile_bags.copy(source, path, metadata={CONTROL_RECORD: {
        "sync": "lockstep", "law": law, "gains": "{}"}})
    assert _imports_after("analyze", path) == []
    assert _imports_after("analyze", path, "--report", tmp_path / "r" / "report.md") == []
    p = rpr_flex("analyze", path)
    assert p.returncode == 0 and f"law {law}" in p.stdout, p.stderr
