"""The controller plugin contract (no rclpy), in the spirit of ros2_control's
ControllerInterface: a Python class that the offline closed loop (control.loop),
controller_node and the simulator's own loop all run the same way.

    class MyLaw(Plugin):
        reads = frozenset({JOINTS})            # the state it needs (default: the joints)

        @dataclass(frozen=True)
        class Gains:                           # its parameters: schema.field(unit, doc, lo,
                                               # hi, default=...), the gains' one owner
            kp: float = field("N/m", "position gain of rho_1", 0.0, 1e7, default=2e4)

        def update(self, t, state):            # every sample t_k = k / rate (s)
            return efforts                     # one per description.actuated, N or N m

Life cycle: `configure(description, gains)` once (the base class keeps both, and the plan
as `self.plan`, then calls reset()), then `update(t, state)` every sample, `reset()` when
the run restarts at t = 0 (a plugin with a state of its own sets it there), `follow(plan)`
when the reference changes live (the trajectory node's accepted changes: from then on the
plugin tracks `plan`, which equals the former plan before the change), `retune(gains)` when
its gains change live (`ros2 param set` on the simulator; checked before: finite, in range). `update` returns the efforts of the actuated joints in description.actuated order;
the runner (control.runner) checks them (length, finite) and holds them over the sample.

The state a plugin reads is what the simulator publishes, as named arrays (State):
JOINTS, /rpr/joint_states: rho_i (m), theta_i, phi_p (rad) and their rates; TIPS,
/rpr/tip_deflection: w_i(l) (m) and rates of every link; MODES, /rpr/modal_states: the
modal coordinates eta_i_j (m) and rates of every link mode. A real robot measures joints
(encoders) and perhaps tip deflections (strain gauges, accelerometers); no real robot
measures modal coordinates: a plugin that reads MODES is a model-based study, not a
controller one could deploy. A plugin declares what it reads in `reads`, so a lockstep
pair moves only that (controller_node subscribes to exactly those topics).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import schema, topics
from ..model.kinematics import tip_deflections
from ..model.layout import Layout
from ..model.params import Manipulator
from ..model.trajectory import Plan

JOINTS, TIPS, MODES = "joints", "tips", "modes"
# what each kind of state is on the wire: the topic that carries it
STATE_TOPICS = {JOINTS: topics.JOINT_STATES, TIPS: topics.TIP_DEFLECTION,
                MODES: topics.MODAL_STATES}


@dataclass(frozen=True)
class NoGains:
    """The Gains of a plugin that has none."""


def gains_of(cls, values: dict | None = None, where: str = "gains"):
    """cls's Gains from {name: value}, the others at their defaults, validated (types,
    ranges): a ParameterError names the first bad one, e.g. 'gains.kp = -1.0 N/m ...'."""
    return schema.build(cls.Gains, dict(values or {}), where)


@dataclass(frozen=True)
class Description:
    """What a plugin is configured with, once: the manipulator it drives (model, limits,
    actuated joints), its sample rate and the reference plan it tracks at the start."""
    manipulator: Manipulator
    rate: float  # Hz: update is called at t_k = k / rate
    plan: Plan

    @property
    def period(self) -> float:
        """s between two samples (the deadline of one update)."""
        return 1.0 / self.rate

    @property
    def actuated(self) -> tuple[str, ...]:
        """The joints update returns efforts for, in this order (N on rho_i, N m else)."""
        return self.manipulator.actuated

    @property
    def limits(self) -> tuple[float, ...] | None:
        """|u| per actuated joint the simulator saturates to (None: unlimited)."""
        return self.manipulator.actuation.limits

    @property
    def joints(self) -> tuple[str, ...]:
        """The joints as /rpr/joint_states names them (layout.Layout)."""
        m = self.manipulator
        return Layout(m.n, m.r).joint_names

    @property
    def links(self) -> tuple[str, ...]:
        """The links as /rpr/tip_deflection names them."""
        return tuple(topics.link_names(self.manipulator.n))

    @property
    def modes(self) -> tuple[str, ...]:
        """The modal coordinates as /rpr/modal_states names them (layout.Layout)."""
        m = self.manipulator
        return Layout(m.n, m.r).modal_names

    def names(self, kind: str) -> tuple[str, ...]:
        """The names of one kind of state (JOINTS, TIPS, MODES), in the simulator's order."""
        return {JOINTS: self.joints, TIPS: self.links, MODES: self.modes}[kind]


@dataclass(frozen=True)
class Signals:
    """Values by name, as a sensor_msgs/JointState carries them: position (m or rad) and
    velocity (its rate), one entry per name, in the order of `names`."""
    names: tuple[str, ...]
    position: np.ndarray
    velocity: np.ndarray

    def __getitem__(self, name: str) -> tuple[float, float]:
        """(position, velocity) of one name."""
        k = self.names.index(name)
        return float(self.position[k]), float(self.velocity[k])


@dataclass(frozen=True)
class State:
    """One sample as a plugin reads it: joints always, tips and modes when it reads them
    (None otherwise: they are not sent)."""
    joints: Signals
    tips: Signals | None = None
    modes: Signals | None = None


class Sensors:
    """What the simulator would publish of a model state y = [X, X'], as the State of the
    kinds in `reads` (the indices found once: called every sample of an offline loop)."""

    def __init__(self, m: Manipulator, reads=frozenset({JOINTS, TIPS, MODES})) -> None:
        self.m, self.reads = m, frozenset(reads)
        lay = Layout(m.n, m.r)
        self.joints = list(lay.joints)
        self.flexible = lay.flexible
        self.names = {JOINTS: lay.joint_names, TIPS: tuple(topics.link_names(m.n)),
                      MODES: lay.modal_names}

    def __call__(self, y: np.ndarray) -> State:
        """The State of the kinds read, from the model state y = [X, X']."""
        half = len(y) // 2
        x, xd = y[:half], y[half:]
        tips = modes = None
        if TIPS in self.reads:
            tips = Signals(self.names[TIPS], tip_deflections(self.m, x),
                           tip_deflections(self.m, xd))
        if MODES in self.reads:
            modes = Signals(self.names[MODES], x[self.flexible].copy(),
                            xd[self.flexible].copy())
        return State(Signals(self.names[JOINTS], x[self.joints], xd[self.joints]), tips, modes)


class Plugin:
    """Base class of a controller plugin (see the module docstring). Subclasses set
    `reads` and `Gains`, override update, and may override configure (calling this one
    first), reset and follow."""

    reads: frozenset = frozenset({JOINTS})
    Gains = NoGains

    def configure(self, description: Description, gains) -> None:
        """Once, before the first update: the model's description and the gains; then
        reset(), as the run starts."""
        self.description, self.gains, self.plan = description, gains, description.plan
        self.reset()

    def update(self, t: float, state: State):
        """The efforts (description.actuated order) to hold over [t, t + period]."""
        raise NotImplementedError

    def reset(self) -> None:
        """The run restarts at t = 0 from its initial state (a simulator reset)."""

    def follow(self, plan: Plan) -> None:
        """Track `plan` from now on (a live trajectory change)."""
        self.plan = plan

    def retune(self, gains) -> None:
        """Use `gains` (an instance of Gains, checked) from the next update on; a plugin that
        derives values from its gains in configure derives them again here."""
        self.gains = gains
