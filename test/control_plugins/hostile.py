"""Controller plugins that misbehave, one way each, for the tests of the guarded runner and
of controller_node (module:Class names, this folder on the Python path). Each answers the
first FAIR samples (t < FAIR_S) as law pd would be asked to (zeros), then misbehaves."""
import sys
import time
from dataclasses import dataclass

from rpr_flex_ros.control.plugin import JOINTS, MODES, TIPS, Plugin
from rpr_flex_ros.schema import field

FAIR_S = 0.0025  # s: samples before this time are answered with zeros


class Fair(Plugin):
    def zeros(self):
        return [0.0] * len(self.description.actuated)


class Raises(Fair):
    def update(self, t, state):
        if t >= FAIR_S:
            raise ZeroDivisionError("the plugin divided by zero")
        return self.zeros()


class ReturnsNan(Fair):
    def update(self, t, state):
        return [float("nan")] + self.zeros()[1:] if t >= FAIR_S else self.zeros()


class WrongLength(Fair):
    def update(self, t, state):
        return self.zeros()[1:] if t >= FAIR_S else self.zeros()


class NotNumbers(Fair):
    def update(self, t, state):
        return "abc" if t >= FAIR_S else self.zeros()


class Exits(Fair):
    def update(self, t, state):
        if t >= FAIR_S:
            sys.exit(0)
        return self.zeros()


class Hangs(Fair):
    """Never returns from its first unfair update (a loop the GIL still switches out of)."""
    def update(self, t, state):
        if t >= FAIR_S:
            print("hostile: hanging", file=sys.stderr, flush=True)
            while True:
                pass
        return self.zeros()


class Sleeps(Fair):
    """Sleeps 60 s in its first unfair update: a long callback to be stopped in."""
    def update(self, t, state):
        if t >= FAIR_S:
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
