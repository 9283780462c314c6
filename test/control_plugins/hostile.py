"""Controller plugins that misbehave, one way each, for the tests of the guarded runner and
of controller_node (module:Class names, this folder on the Python path). Each answers the
samples before FAIR_S (its gain fair_s) with zeros, then misbehaves."""
import sys
import time
from dataclasses import dataclass

from rpr_flex_ros.control.plugin import JOINTS, MODES, TIPS, Plugin
from rpr_flex_ros.schema import field

FAIR_S = 0.0025  # s: samples before this time are answered with zeros


class Fair(Plugin):
    @dataclass(frozen=True)
    class Gains:
        fair_s: float = field("s", "samples before this time are answered with zeros", 0.0,
                              default=FAIR_S)

    def zeros(self):
        return [0.0] * len(self.description.actuated)

    def unfair(self, t) -> bool:
        return t >= self.gains.fair_s


class Raises(Fair):
    def update(self, t, state):
        if self.unfair(t):
            raise ZeroDivisionError("the plugin divided by zero")
        return self.zeros()


class ReturnsNan(Fair):
    def update(self, t, state):
        return [float("nan")] + self.zeros()[1:] if self.unfair(t) else self.zeros()


class WrongLength(Fair):
    def update(self, t, state):
        return self.zeros()[1:] if self.unfair(t) else self.zeros()


class NotNumbers(Fair):
    def update(self, t, state):
        return "abc" if self.unfair(t) else self.zeros()


class Exits(Fair):
    def update(self, t, state):
        if self.unfair(t):
            sys.exit(0)
        return self.zeros()


class Hangs(Fair):
    """Never returns from its first unfair update (a loop the GIL still switches out of)."""
    def update(self, t, state):
        if self.unfair(t):
            print("hostile: hanging", file=sys.stderr, flush=True)
            while True:
                pass
        return self.zeros()


class Sleeps(Fair):
    """Sleeps 60 s in its first unfair update: a long callback to be stopped in."""
    def update(self, t, state):
        if self.unfair(t):
            print("hostile: sleeping", file=sys.stderr, flush=True)
            time.sleep(60.0)
        return self.zeros()


class Slow(Fair):
    """Takes SLOWER times its sample period in every update."""
    SLOWER = 2.0

    def update(self, t, state):
        time.sleep(self.SLOWER * self.description.period)
        return self.zeros()


class ReadsAll(Fair):
    """Reads every kind of state; returns zeros and keeps what it was given."""
    reads = frozenset({JOINTS, TIPS, MODES})

    def reset(self):
        self.seen = []

    def update(self, t, state):
        self.seen.append((t, state))
        return self.zeros()


class BadConfigure(Fair):
    def configure(self, description, gains):
        raise RuntimeError("no hardware here")


class NotAPlugin:
    def update(self, t, state):
        return [0.0, 0.0, 0.0]


class BadGainType(Fair):
    @dataclass(frozen=True)
    class Gains:
        weights: tuple = field("-", "a tuple gain", default=(1.0, 2.0))


raise_on_import = False


class Unbounded(Fair):
    """A gain without a range (the descriptor then has none): only finiteness is checked."""
    @dataclass(frozen=True)
    class Gains:
        fair_s: float = field("s", "samples before this time are answered with zeros",
                              default=1e9)
        k: float = field("N/m", "a gain of any finite value", default=1.0)


class Counts(Fair):
    """Not hostile: a plugin with a run state of its own (its updates since the last reset,
    pushed on rho_1 in mN), so a reset that did not reach it would show in every effort."""
    def reset(self):
        self.calls = 0

    def update(self, t, state):
        self.calls += 1
        return [1e-3 * self.calls] + self.zeros()[1:]
