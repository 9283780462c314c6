"""The look-ahead check of a live trajectory change: the node that holds the state (the
simulator) integrates the changed plan ahead before the trajectory node accepts it, so a
change the kinematic check passes cannot end the run (issue 19: `frequency 30.0` passed it,
then the flexible links carried chain 2 past its stroke and the simulator exited 2).

The trajectory node sends the driving samples (rho_d, theta_d, phi_p: positions, velocities,
accelerations) of the changed plan on the run's sample grid, from the last /clock sample it
heard to the end of the blend plus one revolution of the new circle, at most MAX_LOOKAHEAD s
of sim time, to the simulator's service SERVICE (rcl_interfaces/srv/SetParametersAtomically:
its parameters carry the samples, its result says accepted or why not). The simulator
integrates them with the model from its latest sample, in a thread of its own, for at most
CHECK_WALL s of wall time (the 3-RPR runs ~4 x faster than real time on a loaded 2-core
machine, so ~0.15 s of look-ahead takes ~40 ms), and answers. The trajectory node refuses the
change if a chain leaves its stroke (naming the chain and how far past), if the look-ahead
cannot finish in time, or if no answer comes within ANSWER_TIMEOUT s; where no simulator
serves the check (none runs, or its drive is not the preview: reference_source internal,
effort mode) the kinematic check alone decides and the log line says so.

Both ends take their requests and answers themselves, outside every executor (rcl handles
waited on in a wait set of their own): the trajectory node asks from its parameter
callback, which holds its executor, and the simulator answers from a thread that neither
the executor nor the simulation loop waits for.
"""
from __future__ import annotations

import math
import threading
import time

import numpy as np
from rcl_interfaces.msg import ParameterType
from rcl_interfaces.srv import SetParametersAtomically
from rclpy.parameter import Parameter

from .. import topics
from ..errors import IntegrationError, StrokeError
from ..model.layout import Layout
from ..model.solver import Simulation
from . import claim, messages
from .preview import identity
from .stop import POLL
from .taker import Calls, Requests

SERVICE = f"{claim.SIMULATOR}/check_trajectory"  # in the pipeline's namespace
MAX_LOOKAHEAD = 1.0  # s of sim time checked at most (a longer blend: its start only)
CHECK_WALL = 2.0     # s of wall time the simulator integrates one check at most
ANSWER_TIMEOUT = CHECK_WALL + 1.0  # s the trajectory node waits for the answer
CHUNK = 20           # samples integrated per kernel call (the wall clock is read between)
ROWS = ("positions", "velocities", "accelerations")


def request(first: int, rate: float, pipeline: str, names, pos, vel, acc):
    """The check of the samples first, first + 1, ... (pos, vel, acc: (K, 3) arrays of the
    joints names) at publish rate `rate`, by the trajectory node of frame id pipeline."""
    req = SetParametersAtomically.Request()
    values = [Parameter("first_sample", value=int(first)), Parameter("rate", value=float(rate)),
              Parameter("pipeline", value=pipeline), Parameter("joints", value=list(names))]
    values += [Parameter(name, value=np.asarray(a, float).ravel().tolist())
               for name, a in zip(ROWS, (pos, vel, acc))]
    req.parameters = [p.to_parameter_msg() for p in values]
    return req


def _fields(req) -> dict:
    """The request's parameters by name, of the types `request` writes (ValueError else)."""
    kinds = {"first_sample": ParameterType.PARAMETER_INTEGER,
             "rate": ParameterType.PARAMETER_DOUBLE, "pipeline": ParameterType.PARAMETER_STRING,
             "joints": ParameterType.PARAMETER_STRING_ARRAY,
             **dict.fromkeys(ROWS, ParameterType.PARAMETER_DOUBLE_ARRAY)}
    got = {p.name: p for p in req.parameters}
    if set(got) != set(kinds) or any(got[n].value.type != k for n, k in kinds.items()):
        raise ValueError(f"expected the parameters {', '.join(kinds)} of their types")
    return {name: Parameter.from_parameter_msg(p).value for name, p in got.items()}


def integrate(m, rate: float, k: int, x, xd, drive, pos, vel, acc,
              wall: float = CHECK_WALL) -> str | None:
    """Integrate manipulator m from sample k (coordinates x, rates xd, drive rows (3, 3))
    over the samples k, k + 1, ... at `rate` whose drive is pos, vel, acc ((K, 3), row 0:
    sample k's own), for at most `wall` s of wall time: None if every chain stays in its
    stroke, else why not (one line)."""
    if len(pos) < 2:
        return None  # nothing ahead of the state
    flex = Layout(m.n, m.r).flexible
    deadline = time.monotonic() + wall
    sim = Simulation(m, eta0=x[flex], eta_dot0=xd[flex], drive0=drive, t0=k / rate)
    t = (k + np.arange(len(pos))) / rate
    try:
        for a in range(0, len(pos) - 1, CHUNK):
            b = min(a + CHUNK, len(pos) - 1) + 1
            sim.run_grid(t[a:b], pos[a:b], vel[a:b], acc[a:b])
            if time.monotonic() > deadline and b < len(pos):
                return (f"the simulator's look-ahead reached t = {t[b - 1]:g} s of {t[-1]:g} s "
                        f"in {wall:g} s of wall time: not checked in time")
    except StrokeError as exc:
        side = "0" if exc.limit == 0 else f"l = {exc.limit:g} m"
        return (f"the simulator's look-ahead from t = {t[0]:g} s: chain {exc.chain} would "
                f"leave its stroke after t = {exc.t:.4g} s, rho_{exc.chain} = {exc.rho:.6g} m, "
                f"{exc.past * 1e3:.3g} mm past {side}")
    except IntegrationError as exc:
        return f"the simulator's look-ahead from t = {t[0]:g} s failed: {exc}"
    return None


class Checker:
    """The simulator's side: serves SERVICE from a thread of its own, integrating each
    request from the latest sample the node's loop shared (`share`)."""

    def __init__(self, node) -> None:
        self.node, self.m, self.rate = node, node.m, node.rate
        self.names = topics.drive_names(self.m.driven_chain)
        self.kinematics = identity(self.m)[0]
        self.latest = None  # (k, x, xd, drive rows (3, 3)) of the last sample reached
        self._closing = False
        self._requests = Requests(node)  # taken by the thread below, outside every executor
        self._requests.add(SetParametersAtomically, SERVICE, self._answer)
        self._thread = threading.Thread(target=self._serve, name="lookahead", daemon=True)
        self._thread.start()

    def share(self, k: int, sim: Simulation) -> None:
        """Sample k's state, from the loop right after sim reached it: sim's state and drive
        arrays are new ones after each step, so one tuple of them is read whole."""
        half = len(sim.y) // 2
        self.latest = (k, sim.y[:half], sim.y[half:], sim.drive)

    def _serve(self) -> None:
        while not self._closing:
            self._requests.serve(POLL)

    def _answer(self, req, reply) -> None:
        reason = self.check(req)
        res = SetParametersAtomically.Response()
        res.result.successful, res.result.reason = reason is None, reason or ""
        reply(res)

    def check(self, req) -> str | None:
        """None if the samples keep every chain in its stroke from the latest sample on,
        else why not (one line)."""
        try:
            f = _fields(req)
            k0, pos, vel, acc = f["first_sample"], *(
                np.array(f[n], float).reshape(-1, 3) for n in ROWS)
            if f["joints"] != self.names or f["rate"] != self.rate or \
                    not (len(pos) == len(vel) == len(acc) <= MAX_LOOKAHEAD * self.rate + 1):
                raise ValueError(f"expected the joints {self.names} at {self.rate:g} Hz, at "
                                 f"most {MAX_LOOKAHEAD:g} s of samples")
            if not np.isfinite(pos).all() or not np.isfinite(vel).all() or \
                    not np.isfinite(acc).all():
                raise ValueError("a sample is not finite")
        except (ValueError, TypeError) as exc:
            return f"the simulator's look-ahead cannot read the request: {exc}"
        if messages.pipeline_identity(f["pipeline"])[0] != self.kinematics:
            return (f"the simulator runs another manipulator's kinematics than the changed "
                    f"plan's ({f['pipeline']!r})")
        latest = self.latest
        if latest is None:
            return None  # the run has not started: it starts from the changed plan's t = 0
        k, x, xd, drive = latest
        if k < k0:
            return (f"the simulator is at t = {k / self.rate:g} s, before the look-ahead's "
                    f"start t = {k0 / self.rate:g} s (a reset?): try again")
        ahead = slice(k - k0, len(pos))
        start = time.monotonic()
        reason = integrate(self.m, self.rate, k, x, xd, drive, pos[ahead], vel[ahead],
                           acc[ahead])
        if reason is None and len(pos) - (k - k0) > 1:
            self.node.get_logger().info(
                f"look-ahead of a trajectory change: t = {k / self.rate:g}.."
                f"{(k0 + len(pos) - 1) / self.rate:g} s in every stroke "
                f"({time.monotonic() - start:.3f} s wall)")
        return reason

    def close(self) -> None:
        """Stop serving (the thread ends within a poll and a check)."""
        self._closing = True
        self._thread.join(timeout=2 * POLL + CHECK_WALL)
        self._requests.destroy()


class Asker:
    """The trajectory node's side: `ask(req)` -> None (accepted), the reason it is not, or
    NO_SIMULATOR where no simulator serves the check."""

    NO_SIMULATOR = "no simulator serves the look-ahead"

    def __init__(self, node) -> None:
        self.node = node
        self._calls = Calls(node, SetParametersAtomically, SERVICE)

    @property
    def name(self) -> str:
        """The check service's resolved name."""
        return self.node.resolve_service_name(SERVICE)

    def ask(self, req) -> str | None:
        """Send req and wait up to ANSWER_TIMEOUT s: None (accepted), or why not."""
        if not self._calls.available():
            return self.NO_SIMULATOR
        response = self._calls.call(req, ANSWER_TIMEOUT, POLL)
        if response is None:
            return f"no answer from {self.name} within {ANSWER_TIMEOUT:g} s"
        return None if response.result.successful else response.result.reason

    def close(self) -> None:
        """The client goes (once no ask uses it)."""
        self._calls.destroy()


def samples(plan, first: int, rate: float):
    """The drive of `plan` (model.trajectory.Plan) to look ahead from sample `first`: through
    its last change's blend and one revolution of the circle after it (the start pose when
    f = 0), as Plan.check_reachable covers them, at most MAX_LOOKAHEAD s. -> (pos, vel, acc)
    of the samples first, first + 1, ... and the sim time (s) the look-ahead stops short
    of, None if it covers the whole span."""
    f = plan.trajectory.frequency
    end = plan.settled + (1.0 / f if f > 0 else 0.0)
    last = min(math.ceil(end * rate), first + math.floor(MAX_LOOKAHEAD * rate))
    times = np.arange(first, max(last, first + 1) + 1) / rate
    short = end if last / rate < end else None
    return (*plan.driving(times), short)
