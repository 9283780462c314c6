"""/diagnostics of the simulator (diagnostic_msgs/DiagnosticArray, read by rqt_robot_monitor
and Foxglove): one status per second of wall time, figures over that second.

The simulation loop (main thread) counts into `Monitor.sample`; the timer (spinner thread)
turns the counts into a status. Level WARN while playing below the target real-time factor,
ERROR once, on a fault, before the node exits.
"""
from __future__ import annotations

import threading
import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from std_msgs.msg import Header

from . import sim_control as ctl

PERIOD = 1.0          # s of wall time between two statuses
RTF_TOLERANCE = 0.05  # achieved below (1 - this) x target is WARN: pacing sleeps jitter by ~ms


class Monitor:
    """The simulator's /diagnostics status: real-time factor achieved, step cost, state."""
    def __init__(self, name: str, target_rtf: float) -> None:
        self.name = name
        self.target = target_rtf
        self._lock = threading.Lock()
        self._samples = 0        # published since start (all runs)
        self._steps = 0          # integrated intervals since start
        self._cpu = 0.0          # s of CPU time in the integrator, since start
        self._t = 0.0            # s of sim time now
        self._residual = 0.0     # m, closure residual of the last sample
        self._kernel = np.zeros(2)  # kernel RHS evaluations and steps since start
        self._last = (time.monotonic(), 0.0, 0, 0.0, self._kernel.copy())  # at last status

    def sample(self, t: float, residual: float, cpu: float | None,
               call: dict | None = None) -> None:
        """A sample published at sim time t; cpu: integrator CPU time (s) spent for it,
        None for a start (t = 0, no step); call: the counters of the one kernel call that
        computed it (Simulation.last_call: evaluations, accepted, rejected)."""
        with self._lock:
            self._samples += 1
            self._t, self._residual = t, residual
            if cpu is not None:
                self._steps += 1
                self._cpu += cpu
                if call is not None:
                    self._kernel += (call["evaluations"], call["accepted"] + call["rejected"])
            else:  # a (re)start: the window's sim time restarts too
                self._last = (time.monotonic(), t, self._steps, self._cpu, self._kernel.copy())

    def rebase(self) -> None:
        """Start the window now (the state changed: a paused part is no real-time miss)."""
        with self._lock:
            self._last = (time.monotonic(), self._t, self._steps, self._cpu,
                          self._kernel.copy())

    def status(self, state: int, stamp, extra: dict[str, str]) -> DiagnosticArray:
        """The status of the last PERIOD (extra: further key/values); resets the window."""
        now = time.monotonic()
        with self._lock:
            wall0, t0, steps0, cpu0, kernel0 = self._last
            steps, cpu, t = self._steps - steps0, self._cpu - cpu0, self._t
            rhs, kernel_steps = self._kernel - kernel0
            samples, residual = self._samples, self._residual
            self._last = (now, t, self._steps, self._cpu, self._kernel.copy())
        wall = now - wall0
        achieved = (t - t0) / wall if wall > 0 else 0.0
        level, message = DiagnosticStatus.OK, ctl.NAMES[state]
        if state == ctl.PLAYING and self.target > 0 and steps and \
                achieved < (1.0 - RTF_TOLERANCE) * self.target:
            level = DiagnosticStatus.WARN
            message = f"real-time factor {achieved:.3f} below the target {self.target:g}"
        values = {"state": ctl.NAMES[state],
                  "real_time_factor": f"{achieved:.4f}" if state == ctl.PLAYING else "n/a",
                  "target_real_time_factor": f"{self.target:g}",
                  "cpu_time_per_step_s": f"{cpu / steps:.3e}" if steps else "n/a",
                  # the one kernel call per sample: right-hand sides and integrator steps
                  "kernel_rhs_per_sample": f"{rhs / steps:.2f}" if steps else "n/a",
                  "kernel_steps_per_sample": f"{kernel_steps / steps:.2f}" if steps else "n/a",
                  "closure_residual_m": f"{residual:.3e}",
                  "samples_published": str(samples),
                  "sim_time_s": f"{t:.6f}", **extra}
        return self._array(stamp, level, message, values)

    def fault(self, message: str, stamp) -> DiagnosticArray:
        """An ERROR status naming the fault, with the last sample's figures."""
        with self._lock:
            values = {"state": "fault", "samples_published": str(self._samples),
                      "sim_time_s": f"{self._t:.6f}"}
        return self._array(stamp, DiagnosticStatus.ERROR, message, values)

    def _array(self, stamp, level, message, values) -> DiagnosticArray:
        status = DiagnosticStatus(level=level, name=f"{self.name}: simulation",
                                  message=message, hardware_id=self.name,
                                  values=[KeyValue(key=k, value=v) for k, v in values.items()])
        return DiagnosticArray(header=Header(stamp=stamp), status=[status])
