"""`ros2 param dump` of every node lists all its parameters, and the dumps fed back as params
files reproduce the run bit for bit; `ros2 param set` of a misspelt name names the nearest
declared one; `ros2 run ... NODE --help` prints the parameters and starts nothing."""
from __future__ import annotations

import signal

import yaml
from mcap.reader import make_reader

from rpr_flex_ros import topics
from rpr_flex_ros.nodes import parameters, recorder

from integration.harness import assert_clean_exit
from .tools import TIMEOUT

NODES = {"trajectory_node": parameters.TRAJECTORY, "simulator_node": parameters.SIMULATOR,
         "controller_node": parameters.CONTROLLER, "recorder_node": recorder.RECORDER}
# the probe that opens the simulator's gate (wait_for_subscribers 2: the recorder and it);
# the trajectory node has none: gated, it serves no parameter service until the gate opens
PROBED = (topics.PLATFORM_POSE, topics.REFERENCE_POSE, topics.JOINT_STATES,
          topics.EFFORT_COMMAND)
# topics whose bytes depend on more than the run: the preview names a random pipeline id,
# the parameter events carry wall-clock stamps
NOT_COMPARED = {topics.ACTUATOR_COMMAND.name, topics.PARAMETER_EVENTS.name}


def _closed_loop(jazzy, tmp_path, bag, dumps=None):
    """A 1-RPR closed loop (law pd, lockstep) of the four nodes, each given either the
    parameters below or its dump, gated on a probe started once they are up; returns the
    probe's messages (raw) and the dumps taken while the nodes waited."""
    shared = ["-p", "manipulator:=1rpr", "-p", "publish_rate:=500.0",
              "-p", "overrides:=[link.diameter=0.011]"]
    gate = ["-p", "wait_for_subscribers:=2"]
    given = {"trajectory_node": shared + ["-p", "radius:=0.025"],
             "simulator_node": shared + gate + ["-p", "actuation:=effort", "-p",
                                                "sync:=lockstep", "-p", "duration:=0.04",
                                                "-p", "modes:=2"],
             "controller_node": shared + ["-p", "law:=pd", "-p", "modes:=2", "-p",
                                          "gains.kp_rho:=21000.0"],
             "recorder_node": ["-p", "manipulator:=1rpr", "-p", "modes:=2", "-p",
                               "overrides:=[link.diameter=0.011,actuation.mode=effort]",
                               "-p", "sync:=lockstep", "-p", "law:=pd", "-p",
                               "gains:=[kp_rho=21000.0]", "-p", f"output:={bag}",
                               "-p", "overwrite:=true"]}
    procs = {}
    for name in NODES:
        args = ["--params-file", str(dumps[name])] if dumps else given[name]
        procs[name] = jazzy.start("run", "rpr_flex_ros", name, "--ros-args", *args)
    procs["simulator_node"].wait_for_line("waiting for 2 subscriber", timeout=TIMEOUT)
    taken = {}
    for name in NODES:
        done = jazzy.param("dump", f"/{name}")
        assert done.returncode == 0, done.stdout + done.stderr
        taken[name] = tmp_path / f"{name}.{'again' if dumps else 'first'}.yaml"
        taken[name].write_text(done.stdout)
    out = tmp_path / f"probe_{'again' if dumps else 'first'}.pkl"
    probe = jazzy.probe(out, *(f"{t.name}=0" for t in PROBED))
    assert_clean_exit(procs["simulator_node"], timeout=TIMEOUT)
    for proc in [procs[n] for n in NODES if n != "simulator_node"] + [probe]:
        proc.signal(signal.SIGINT)
        assert_clean_exit(proc, timeout=TIMEOUT)
    return taken


def _messages(bag) -> dict[str, list[tuple[int, bytes]]]:
    with open(bag, "rb") as f:
        out = {}
        for _, channel, message in make_reader(f).iter_messages():
            if channel.topic not in NOT_COMPARED:
                out.setdefault(channel.topic, []).append((message.log_time, message.data))
    return out


def test_param_dump_lists_every_parameter_and_reruns_the_run_bit_for_bit(jazzy, tmp_path):
    first, again = tmp_path / "first.mcap", tmp_path / "again.mcap"
    dumps = _closed_loop(jazzy, tmp_path, first)
    for name, path in dumps.items():
        (section,) = yaml.safe_load(path.read_text()).values()
        dumped = section["ros__parameters"]
        assert {s.name for s in NODES[name]} <= set(dumped), (name, path.read_text())
        assert None not in dumped.values(), (name, dumped)
    assert yaml.safe_load(dumps["controller_node"].read_text())["/controller_node"][
        "ros__parameters"]["gains"]["kp_rho"] == 21000.0  # gains.kp_rho, nested by the dump
    first.rename(tmp_path / "first_kept.mcap")  # its output name is in the dump
    dumps_again = _closed_loop(jazzy, tmp_path, first, dumps)
    first.rename(again)
    for name in NODES:  # the dumps of the rerun are the dumps it was given
        assert dumps_again[name].read_text() == dumps[name].read_text(), name
    want, got = _messages(tmp_path / "first_kept.mcap"), _messages(again)
    assert set(want) >= {topics.JOINT_STATES.name, topics.EFFORT_COMMAND.name}
    assert len(want[topics.JOINT_STATES.name]) == 21  # 0.04 s at 500 Hz, t = 0 included
    for topic in want:  # the samples (their stamps are sim time), byte for byte
        assert [d for _, d in got[topic]] == [d for _, d in want[topic]], topic


def test_a_misspelt_name_at_run_time_names_the_nearest_one(jazzy):
    sim = jazzy.start("run", "rpr_flex_ros", "simulator_node", "--ros-args", "-p",
                      "manipulator:=1rpr", "-p", "reference_source:=internal", "-p",
                      "duration:=0.0", "-p", "real_time_factor:=0.1")
    sim.wait_for_line("publishing from t = 0")
    refused = jazzy.param("set", "/simulator_node", "real_time_factr", "2.0")
    assert ("Setting parameter failed: unknown parameter 'real_time_factr' refused: "
            "simulator_node declares no such parameter (did you mean 'real_time_factor'?)"
            ) in refused.stdout + refused.stderr, refused
    listed = jazzy.ros2("param", "list", "--no-daemon", "/simulator_node").stdout.split()
    assert {s.name for s in parameters.SIMULATOR} <= set(listed)
    sim.signal(signal.SIGINT)
    assert_clean_exit(sim)


def test_help_on_every_node_prints_its_parameters_and_exits_0(jazzy):
    for name, specs in NODES.items():
        done = jazzy.ros2("run", "rpr_flex_ros", name, "--help", timeout=TIMEOUT)
        assert done.returncode == 0, done.stdout + done.stderr
        assert done.stdout.startswith(f"usage: {name} ")
        assert all(f"\n  {s.name} (" in done.stdout for s in specs), done.stdout
