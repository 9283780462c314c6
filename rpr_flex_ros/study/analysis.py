"""Offline error analysis of recorded runs (no rclpy): platform pose aligned with the
reference by stamp, figures through metrics.run_metrics (the one definition `compare` uses),
and the paper's figures (Figs 4, 5, 7-11) drawn from the bags.

One bag may hold several runs: a simulator reset (or a new simulator on a running pipeline)
starts again at t = 0, so a topic's stamps going back begin a new run, analysed on its own
(key `1rpr#2`, label "... (run 2)")."""
from __future__ import annotations

from collections import Counter

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import output, topics
from ..bag.reader import Bag
from ..errors import BagError, ParameterError, quote
from ..model import params
from ..model.kinematics import deviation
from ..model.layout import Layout
from . import paper
from .metrics import closed_loop_metrics, run_metrics


def _ns(stamp) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def _yaw(q) -> float:
    return 2.0 * math.atan2(q.z, q.w)  # planar pose: rotation about z only


@dataclass
class Run:
    """One bag's aligned time series (SI): row k of every array is sim time t[k]."""
    bag: Path
    key: str                  # 1rpr | 2rpr | 3rpr, else the bag's stem
    label: str
    parameters: dict
    t: np.ndarray             # s
    pose: np.ndarray          # (N, 3) x_p, y_p (m), phi_p (rad)
    reference: np.ndarray     # (N, 3) desired
    tip: np.ndarray           # (N, n) w_i(l) (m); NaN where not recorded
    joints: dict              # name -> (N,) position (m or rad)
    actuator: np.ndarray      # (N, 3) force (N), torque (N m), platform torque (N m); NaN: not recorded
    missing: int              # grid samples absent between the run's first and last pose
    #                           or reference stamp (a pose without its reference included)
    step: float = 0.0         # s between samples (median stamp difference; 0: one sample)
    unmatched: dict = dataclasses.field(default_factory=dict)  # topic -> stamps of the run
    #                           on it without a partner on the other pose topic
    recorded: tuple = (0.0, 0.0)  # s, first and last pose or reference stamp of the run
    efforts: dict = dataclasses.field(default_factory=dict)  # joint -> (N,) effort, N / N m
    control: dict = dataclasses.field(default_factory=dict)  # sync, law, gains (effort mode)

    @property
    def deviation(self) -> np.ndarray:
        """|P_actual - P_desired| (m) at equal stamps."""
        return deviation(self.pose, self.reference)

    @property
    def window(self) -> float:
        """The study window of the recorded parameters, else the default one (the paper's
        first 100 ms, params.Study)."""
        return float(self.parameters.get("study", {}).get("window", params.Study().window))

    def manipulator(self) -> params.Manipulator:
        """The recorded manipulator (BagError where the bag has no parameters)."""
        if not self.parameters:
            raise BagError(f"{self.bag}: no manipulator parameters recorded (metadata "
                           f"record rpr_flex_ros)")
        return params.from_dict(self.parameters)

    def metrics(self, window: float | None = None) -> dict:
        """Figures over [0, window]; an explicit window must lie inside the recording (a
        run that ended early, e.g. by a reset, is figured over what it has; `samples` says
        how many, `samples_missing` counts the gaps)."""
        w = self.window if window is None else window
        if not (math.isfinite(w) and w > 0):
            raise BagError(f"{self.bag}: window = {w} s must be a finite number > 0")
        end = float(self.t[-1])
        if window is not None and w - end > 0.5 * self.step + 1e-9:
            raise BagError(f"{self.bag}: --window {w:g} s exceeds the recording, which ends "
                           f"at t = {end:g} s")
        if self.t[0] > w + 1e-9:
            raise BagError(f"{self.bag} ({self.label}): no sample in the window 0..{w:g} s: "
                           f"its poses and references meet only over {self.t[0]:g}..{end:g} s")
        out = run_metrics(self.t, self.deviation, self.tip, self.actuator,
                          np.full(len(self.t), np.nan), w)
        out.pop("max_constraint_residual_m")  # the closure residual is not on the topics
        # the paper's figures only beside a run of the paper's study (its parameters and
        # window, known from the recorded parameters), none beside anything else: why not
        differs = (paper.differences(self.key, self.manipulator(), w) if self.parameters
                   else ["no manipulator parameters recorded (recorder parameter manipulator)"])
        return paper.beside_paper({"bag": str(self.bag), "manipulator": self.key, **out,
                                   "samples_missing": self.missing,
                                   "samples_unmatched": self.unmatched},
                                  {} if differs else paper.PAPER[self.key], differs)

    @property
    def has_reference(self) -> bool:
        """Whether the run recorded a reference pose (one's own controller may not)."""
        return bool(np.isfinite(self.reference[:, 0]).any())

    def coverage(self) -> str:
        """'' if the aligned series covers every pose and reference of the run, else what
        the figures leave out (e.g. a reference that ends early: its node died; none at
        all: no deviation)."""
        if not self.has_reference:
            return (f"{self.bag} ({self.label}): no {topics.REFERENCE_POSE.name} recorded, so "
                    "no deviation figures (n/a); the tip deflections and efforts are figured. "
                    "A reference comes from a trajectory node or the simulator's own "
                    "(reference_source internal)")
        if not any(self.unmatched.values()):
            return ""
        alone = ", ".join(f"{n} on {topic}" for topic, n in self.unmatched.items() if n)
        return (f"{self.bag} ({self.label}): the figures cover t = {self.t[0]:g}..{self.t[-1]:g} "
                f"s, where both poses are recorded, of a run recorded over "
                f"{self.recorded[0]:g}..{self.recorded[1]:g} s; samples without their partner "
                f"pose: {alone}")


    @property
    def effort_mode(self) -> bool:
        """Whether the run was in effort mode (recorded actuation.mode)."""
        return self.parameters.get("actuation", {}).get("mode") == "effort"

    def actuation(self) -> dict:
        """What drove the run: actuation mode, actuated joints, limits, and for a closed loop
        sync, law and gains (the recorded metadata)."""
        m = self.manipulator()
        return {"mode": m.actuation.mode, "joints": list(m.actuated),
                "limits": list(m.actuation.limits) if m.actuation.limits else None,
                **self.control}

    def closed_loop(self, window: float | None = None) -> dict:
        """Closed-loop figures (metrics.closed_loop_metrics) over [0, window] (default: the
        whole run) and the residual vibration after the reference comes to rest
        (trajectory.stop_time + stop_duration), of an effort-mode run."""
        m = self.manipulator()
        tr = m.trajectory
        rest = None if tr.stop_time is None else tr.stop_time + tr.stop_duration
        return closed_loop_metrics(self.t, self.deviation, self.tip,
                                   {j: self.efforts[j] for j in m.actuated},
                                   float(self.t[-1]) if window is None else window, rest)


READ = (topics.PLATFORM_POSE, topics.REFERENCE_POSE, topics.TIP_DEFLECTION, topics.JOINT_STATES)


def _series(bag: Bag, topic: str) -> list[dict[int, object]]:
    """The topic's messages by stamp, one dict per run: a stamp of t = 0 after others (a
    reset, also right after another one) or earlier than the one before it (the clock went
    back) starts the next run. BagError for a stamp that repeats within a run: which of
    the two is the sample cannot be told."""
    runs, last, repeats = [{}], None, []
    for _, ros in bag.decoded([topic]):
        t = _ns(ros.header.stamp)
        if last is not None and (t < last or t == 0):
            runs.append({})
        if t in runs[-1]:
            repeats.append((t, len(runs)))
        runs[-1][t] = ros
        last = t
    if repeats:
        t, run = repeats[0]
        raise BagError(f"{bag.path}: {topic} holds two messages stamped t = {t * 1e-9:.9g} s "
                       f"in run {run} ({len(repeats)} such stamps): which is the sample cannot "
                       f"be told")
    return runs


def load(path) -> list[Run]:
    """Read one bag and align each run in it. Clear errors for a bag without pose or
    reference samples, or whose topics disagree on the number of runs."""
    path = Path(path)
    with Bag(path) as bag:
        present = bag.counts
        if present.get(topics.PLATFORM_POSE.name, 0) == 0:
            raise BagError(f"{path}: no messages on {topics.PLATFORM_POSE.name} "
                           f"({topics.PLATFORM_POSE.type}): no run to analyse")
        for topic in READ:
            found = bag.topics.get(topic.name, topic.type)
            if found != topic.type:
                raise BagError(f"{path}: {topic.name} has type {quote(found)}, expected "
                               f"{topic.type}")
        pkg = bag.package()
        control = bag.control()
        if pkg["parameters"]:
            try:
                params.from_dict(pkg["parameters"])
            except ParameterError as exc:
                raise BagError(f"{path}: recorded manipulator parameters (metadata record "
                               f"rpr_flex_ros) are invalid: {exc}") from None
        series = {t: _series(bag, t.name) for t in READ}
    count = len(series[topics.PLATFORM_POSE])
    for topic, runs in series.items():
        if runs != [{}] and len(runs) != count:
            raise BagError(f"{path}: {topic.name} holds {len(runs)} runs (its stamps go back "
                           f"{len(runs) - 1} times), {topics.PLATFORM_POSE.name} {count}")
    out = []
    for i in range(count):
        run = _align(path, pkg, *(runs[i] if runs != [{}] else {} for runs in series.values()))
        run.control = control
        if count > 1:
            run.key, run.label = f"{run.key}#{i + 1}", f"{run.label} (run {i + 1})"
        out.append(run)
    return out


def _align(path, pkg, poses, refs, tips, joints) -> Run:
    """One run's series aligned by stamp; a run without a reference at all (none recorded:
    no trajectory node, no reference of the simulator's own) on its poses' stamps, with a
    NaN reference."""
    stamps = sorted(set(poses) & set(refs)) if refs else sorted(poses)
    if not stamps:
        raise BagError(f"{path}: no {topics.PLATFORM_POSE.name} stamp matches a "
                       f"{topics.REFERENCE_POSE.name} stamp")
    t = np.array(stamps, float) * 1e-9
    parameters = pkg["parameters"]
    n = len(parameters.get("chains", [])) or max((len(m.position) for m in tips.values()),
                                                 default=1)
    _check_names(path, pkg, n, tips, joints)
    driven = int(parameters.get("driven_chain", 1))

    def pose_row(msg):
        p = msg.pose
        return (p.position.x, p.position.y, _yaw(p.orientation))

    tip = np.array([list(tips[s].position) if s in tips else [np.nan] * n for s in stamps],
                   float).reshape(len(stamps), -1)
    names = Layout(n, 0).joint_names
    joint_rows = [dict(zip(joints[s].name, zip(joints[s].position, joints[s].effort
                                               or [np.nan] * len(joints[s].name))))
                  if s in joints else {} for s in stamps]
    nan2 = (np.nan, np.nan)
    drive = topics.drive_names(driven)
    actuator = np.array([[row.get(name, nan2)[1] for name in drive] for row in joint_rows],
                        float)
    grid = np.diff(stamps)
    step = int(np.median(grid)) if len(grid) else 0
    both = [*poses, *refs]
    first, last = min(both), max(both)
    missing = int(round((last - first) / step)) + 1 - len(stamps) if step else 0
    key = pkg["manipulator"] if pkg["manipulator"] in params.NAMED else path.stem
    return Run(bag=path, key=key, label=parameters.get("name", key), parameters=parameters,
               t=t, pose=np.array([pose_row(poses[s]) for s in stamps]),
               reference=np.array([pose_row(refs[s]) if refs else (np.nan,) * 3
                                   for s in stamps]), tip=tip,
               joints={nm: np.array([row.get(nm, nan2)[0] for row in joint_rows])
                       for nm in names},
               actuator=actuator, missing=missing, step=step * 1e-9,
               unmatched={topics.PLATFORM_POSE.name: len(poses) - len(stamps),
                          topics.REFERENCE_POSE.name: len(refs) - len(stamps) if refs else 0},
               recorded=(first * 1e-9, last * 1e-9),
               efforts={nm: np.array([row.get(nm, nan2)[1] for row in joint_rows])
                        for nm in names})


def _check_names(path, pkg, n: int, tips: dict, joints: dict) -> None:
    """Every tip deflection and joint state must name the links and joints of the recorded
    manipulator (n chains; joint states recorded before phi_p joined them lack it): messages
    of another manipulator than the metadata names are refused, never labelled as it."""
    joint_names = list(Layout(n, 0).joint_names)
    allowed = {topics.TIP_DEFLECTION.name: (topics.link_names(n),),
               topics.JOINT_STATES.name: (joint_names, joint_names[:-1])}
    for topic, series in ((topics.TIP_DEFLECTION.name, tips),
                          (topics.JOINT_STATES.name, joints)):
        names = next((list(m.name) for m in series.values()
                      if list(m.name) not in allowed[topic]), None)
        if names is not None:
            of = f"manipulator {pkg['manipulator']}" if pkg["parameters"] else "run"
            raise BagError(f"{path}: {topic} names {quote(names)}, not the {n}-chain "
                           f"{of}'s {quote(allowed[topic][0])}: its messages and its "
                           f"metadata are of different manipulators")


def analyze(paths, window: float | None = None) -> tuple[list[Run], dict[str, dict]]:
    """Runs and their figures keyed by manipulator (the bag's stem if unknown); a key that
    several bags share names each bag's file too ('3rpr (a.mcap)'), one bag given twice its
    place in the list."""
    runs = [run for p in paths for run in load(p)]
    shared = Counter(run.key for run in runs)
    results = {}
    for i, run in enumerate(runs):
        key = run.key if shared[run.key] == 1 else f"{run.key} ({run.bag.name})"
        if key in results:
            key = f"{key} #{i + 1}"
        results[key] = run.metrics(window)
        if run.coverage():
            results[key]["warnings"] = [run.coverage()]
        if run.parameters:
            results[key]["actuation"] = run.actuation()
        if run.effort_mode:  # a closed loop: its window and the whole run (residual)
            results[key]["closed_loop"] = {"paper": run.closed_loop(results[key]["window_s"]),
                                           "whole": run.closed_loop()}
    return runs, results


FIGURE_RUNS = 12  # runs drawn in one figure at most (one Fig 10 panel each)


def _coincide(runs: list[Run], joint: str, equation: int) -> str:
    """Why the runs' curves of `joint` (rho_1 or theta_1) coincide, where they must: every
    run prescribed by chain 1 on the same circle, whose geometry (base joint, attachment,
    link length, platform) is the same; '' otherwise (or for one run)."""
    if len(runs) < 2 or not all(r.parameters for r in runs):
        return ""
    ms = [r.manipulator() for r in runs]

    def drive(m):
        ch = m.chains[0]
        return (m.effort_mode, m.driven_chain, m.trajectory, ch.base_joint,
                ch.attachment_angle, m.link.length, m.platform.attachment_radius)
    if ms[0].effort_mode or ms[0].driven_chain != 1 or len({drive(m) for m in ms}) > 1:
        return ""
    return (f"\nidentical for the {len(runs)} runs: each prescribes {joint} by Eq {equation}, "
            "the rigid IK of chain 1 for the same Eq 22 pose,\nand chain 1's geometry is "
            "the same in each (the flexible links change the other chains, not this one)")


def figures(runs: list[Run], folder) -> dict[str, str]:
    """PNG figures like the paper's Figs 4, 5, 7-11 -> {figure id: file name}. The time and
    path figures draw the first FIGURE_RUNS runs and say so in their titles (300 runs made
    a Fig 10 of 300 panels and legends of 300 lines); the workspace figures each distinct
    manipulator once."""
    from . import plots
    folder = output.make_dir(folder)
    out = {}
    every, runs = runs, runs[:FIGURE_RUNS]
    shown = f" (runs 1-{len(runs)} of {len(every)})" if len(every) > len(runs) else ""

    def curves(get):
        return [(r.label, r.t, get(r)) for r in runs]

    series = {
        "fig07_rho1": (curves(lambda r: r.joints["rho_1"]), "rho_1 (mm)", 1e3,
                       "Fig 7: rho_1(t)" + _coincide(runs, "rho_1", 23)),
        "fig08_theta1": (curves(lambda r: r.joints["theta_1"]), "theta_1 (rad)", 1.0,
                         "Fig 8: theta_1(t)" + _coincide(runs, "theta_1", 24)),
        "fig09_tip1": (curves(lambda r: r.tip[:, 0]), "w_1(l) (mm)", 1e3,
                       "Fig 9: tip deflection of link 1"),
        "fig11_deviation": (curves(lambda r: r.deviation), "|P - P_des| (mm)", 1e3,
                            "Fig 11: end-effector deviation"),
    }
    for name, (data, ylabel, scale, title) in series.items():
        out[name] = f"{name}.png"
        plots.time_figure(data, ylabel, title + shown, str(folder / out[name]), scale)
    out["fig10_path"] = "fig10_path.png"
    plots.path_figure([(r.label, r.reference[:, :2], r.pose[:, :2]) for r in runs],
                      str(folder / out["fig10_path"]),
                      "Fig 10: desired and actual end-effector paths" + shown)
    with_params = [r for r in every if r.parameters]
    if with_params:
        # each distinct manipulator once: a bag of 300 runs of one manipulator is one
        # workspace, not 300 (2.77 GB and a MemoryError)
        ms = list(dict.fromkeys(r.manipulator() for r in with_params))
        phi = ms[0].trajectory.orientation
        largest_n = max(ms, key=lambda m: m.n)
        out["fig04_workspace"] = "fig04_workspace.png"
        plots.workspace_figure([largest_n], phi, str(folder / out["fig04_workspace"]))
        if len(ms) > 1:
            out["fig05_workspaces"] = "fig05_workspaces.png"
            plots.workspace_figure(ms, phi, str(folder / out["fig05_workspaces"]))
    return out
