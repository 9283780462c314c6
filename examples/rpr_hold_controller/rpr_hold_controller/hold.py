from dataclasses import dataclass

from rpr_flex_ros.control.plugin import Plugin
from rpr_flex_ros.schema import field


class Hold(Plugin):
    """Holds rho_1 where the run starts (PD); no effort on the other actuated joints."""

    @dataclass(frozen=True)
    class Gains:
        kp: float = field("N/m", "position gain of rho_1", 0.0, 1e7, default=2e4)
        kd: float = field("N s/m", "rate gain of rho_1", 0.0, 1e5, default=2e2)

    def reset(self):
        self.hold = None  # rho_1 of the run's first sample, taken by update

    def update(self, t, state):
        rho, rate = state.joints["rho_1"]  # m, m/s
        if self.hold is None:
            self.hold = rho
        u = dict.fromkeys(self.description.actuated, 0.0)  # N or N m, by joint name
        u["rho_1"] = self.gains.kp * (self.hold - rho) - self.gains.kd * rate
        return list(u.values())
