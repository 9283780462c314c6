#!/usr/bin/env python3
"""Independent baseline for the speed benchmark (issue 2): the n-RPR manipulator with flexible
intermediate links modelled in Exudyn (C++ flexible multibody engine) with ANCF cable elements.

Run it with the separate venv that has Exudyn (never the project's venv):

    python3 -m venv /work/exu-venv
    /work/exu-venv/bin/pip install -r benchmarks/requirements-exudyn.txt
    /work/exu-venv/bin/python benchmarks/exudyn_3rpr.py --duration 0.5

It prints one JSON line at the end (engine, version, wall time of the whole process, max
deviation over the study window, step size, steps, ...).

Model (SI units, all values read from msg_config/manipulators/<name>.yaml):
  * each chain i: the cylinder A_iB_i is a RigidBody2D whose reference point is the base joint
    A_i (held there by two coordinate constraints: a revolute joint to the ground), rotational
    inertia I_c about A_i; its translational mass plays no role since A_i is fixed.
  * the slider at B_i is massless: the clamped end (node 0) of the flexible link is tied to the
    cylinder by a JointPrismatic2D (constrainRotation): node 0 stays on the cylinder axis and the
    beam slope at node 0 stays parallel to it (deflection and slope zero at B_i: the cantilever),
    while the distance rho_i = |B_i - A_i| along the axis is free.
  * flexible link B_iC_i: N ANCFCable2D elements (default 8), mass per length rho*A, bending
    stiffness EI, axial stiffness EA (E times the area), no damping, no rotary inertia.
  * the platform is a RigidBody2D with reference point P (its centre of mass), m_p, I_p; the tip
    of each link is pinned to the platform point C_i = P + r_PC e(phi_i + phi_p) by a
    JointRevolute2D.
  * driving constraints (paper Eqs 23-25): phi_p = const by a coordinate constraint on the
    platform rotation; theta_1(t) by a coordinate constraint on cylinder 1's rotation with an
    offset user function; rho_1(t) by a coordinate constraint on the x coordinate of link 1's
    node 0 (B_1 stays on the axis of cylinder 1, whose angle is prescribed, so x_B1(t) =
    X_A1 + rho_1(t) cos theta_1(t) fixes rho_1; |cos theta_1| ~ 0.85 on this trajectory).
    rho_1(t), theta_1(t) come from the rigid inverse kinematics of chain 1 along P_des(t).
  * initial state: links straight and unstretched, every body at the rigid configuration and
    rigid velocity of the trajectory at t = 0 (start at full speed); the passive chains from
    their own rigid inverse kinematics. Exudyn computes consistent initial accelerations.
  * time integration: generalized-alpha (index 3, Exudyn's default) with fixed step.

Differences to the paper's model (the project's core): this one is a full geometrically
nonlinear beam (axial stretching, the -w*theta_dot velocity term and all large-rotation terms
included, discretised by finite elements instead of 3 clamped-free modes).
"""
from __future__ import annotations

import time

_T_SCRIPT0 = time.perf_counter()

import argparse
import json
import math
import os
import resource

import numpy as np

_T_IMPORT0 = time.perf_counter()
import exudyn as exu
from exudyn.itemInterface import (CoordinateConstraint, MarkerBodyPosition, MarkerBodyRigid,
                                  MarkerNodeCoordinate, NodePoint2DSlope1, NodePointGround,
                                  NodeRigidBody2D, ObjectANCFCable2D, ObjectJointPrismatic2D,
                                  ObjectJointRevolute2D, RigidBody2D, SensorNode)
_T_IMPORT1 = time.perf_counter()

import yaml

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

# Time step: step halving of the 3-RPR (8 elements, spectral radius 0.9) gives a max deviation
# over 0..0.1 s (1 kHz samples) of 10.00229 / 10.00497 / 10.00501 / 10.00485 / 10.00498 /
# 10.00493 / 10.00494 / 10.00494 mm for h = 8e-4 ... 6.25e-6 s. h = 4e-4 s already gives 10.005,
# but only by luck: its deviation series is 0.23 mm off. At h = 1e-4 s every 1 kHz sample over
# 0..0.1 s lies within 1.6e-3 mm of the h = 6.25e-6 s run (8.4e-3 mm over 0..0.5 s), and the
# max is within 9e-5 mm of it.
DEFAULT_STEP = 1e-4
DEFAULT_RHO_INF = 0.9        # generalized-alpha, Exudyn's default (1.0 gives the same digits)
DEFAULT_SOLVER = "sparse"    # EigenSparse: ~15 % faster than EXUdense for this model
DEFAULT_NEWTON_RTOL = 1e-6   # same max deviation to 7 digits as with 1e-8, fewer iterations
NEWTON_ATOL = 1e-7


def process_elapsed() -> float:
    """Wall time since this process was started (Linux: /proc), else since the script began."""
    try:
        with open("/proc/self/stat") as f:
            fields = f.read().rsplit(")", 1)[1].split()
        start_ticks = float(fields[19])  # field 22 (starttime), counted after the comm field
        with open("/proc/uptime") as f:
            uptime = float(f.read().split()[0])
        return uptime - start_ticks / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError):
        return time.perf_counter() - _T_SCRIPT0


def e2(a: float) -> np.ndarray:
    return np.array([math.cos(a), math.sin(a)])


def n2(a: float) -> np.ndarray:
    return np.array([-math.sin(a), math.cos(a)])


class Manipulator:
    """Parameters (from the project's YAML) and the rigid inverse kinematics of each chain."""

    def __init__(self, path: str):
        with open(path) as f:
            cfg = yaml.safe_load(f)
        self.name = cfg["name"]
        lk = cfg["link"]
        self.l = float(lk["length"])
        d = float(lk["diameter"])
        E = float(lk["youngs_modulus"])
        rho = float(lk["density"])
        area = math.pi * d ** 2 / 4.0
        self.rhoA = rho * area
        self.EI = E * math.pi * d ** 4 / 64.0
        self.EA = E * area
        self.I_c = float(cfg["cylinder"]["inertia"])
        pf = cfg["platform"]
        self.b = float(pf["side"])
        self.r_pc = self.b / math.sqrt(3.0)
        self.m_p = float(pf["mass"])
        self.I_p = float(pf["inertia"])
        self.A = [np.array(c["base_joint"], float) for c in cfg["chains"]]
        self.phi = [float(c["attachment_angle"]) for c in cfg["chains"]]
        self.driven = int(cfg["driven_chain"]) - 1
        tr = cfg["trajectory"]
        self.R = float(tr["radius"])
        self.f = float(tr["frequency"])
        self.phi_p = float(tr["orientation"])
        c = tr["centre"]
        self.centre = np.array([-self.R, 0.0]) if c is None else np.array(c, float)
        self.window = float(cfg["study"]["window"])
        for key in ("force", "torque", "harmonic_force", "harmonic_torque"):
            if np.any(np.asarray(cfg.get("load", {}).get(key, 0.0)) != 0.0):
                raise SystemExit(f"exudyn baseline: external load '{key}' is not modelled")
        if float(cfg.get("model", {}).get("damping_ratio", 0.0)) != 0.0:
            raise SystemExit("exudyn baseline: damping is not modelled")

    def p_des(self, t: np.ndarray) -> np.ndarray:
        """Desired platform centre (paper Eq 22) at the times t, shape (len(t), 2)."""
        w = 2.0 * math.pi * self.f
        return self.centre + self.R * np.stack([np.cos(w * t), np.sin(w * t)], axis=1)

    def p_des_scalar(self, t: float):
        """Desired platform centre and its velocity at one time t."""
        w = 2.0 * math.pi * self.f
        p = self.centre + self.R * np.array([math.cos(w * t), math.sin(w * t)])
        v = self.R * w * np.array([-math.sin(w * t), math.cos(w * t)])
        return p, v

    def chain_ik(self, i: int, t: float):
        """Rigid inverse kinematics of chain i at time t: rho, theta, rho_dot, theta_dot."""
        p, v = self.p_des_scalar(t)
        C = p + self.r_pc * e2(self.phi[i] + self.phi_p)  # phi_p constant: C_dot = P_dot
        D = C - self.A[i]
        dist = float(np.hypot(D[0], D[1]))
        theta = math.atan2(D[1], D[0])
        rho_dot = float(e2(theta) @ v)
        theta_dot = float(n2(theta) @ v) / dist
        return dist - self.l, theta, rho_dot, theta_dot


def build(mbs, man: Manipulator, n_el: int):
    """Add the model to mbs; return the platform node and the per-chain items."""
    le = man.l / n_el
    ground = mbs.AddNode(NodePointGround(referenceCoordinates=[0.0, 0.0, 0.0]))
    mg = mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=ground, coordinate=0))

    def fix(node, coord, offset_fn=None):
        m = mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=node, coordinate=coord))
        kw = {"offsetUserFunction": offset_fn} if offset_fn is not None else {}
        return mbs.AddObject(CoordinateConstraint(markerNumbers=[mg, m], offset=0.0, **kw))

    # platform: reference point P = desired centre at t = 0, prescribed orientation
    p0, v0 = man.p_des_scalar(0.0)
    n_plat = mbs.AddNode(NodeRigidBody2D(referenceCoordinates=[p0[0], p0[1], man.phi_p],
                                         initialVelocities=[v0[0], v0[1], 0.0]))
    b_plat = mbs.AddObject(RigidBody2D(mass=man.m_p, inertia=man.I_p, nodeNumber=n_plat))
    fix(n_plat, 2)  # phi_p(t) = phi_p(0): Eq 25

    chains = []
    cable = dict(length=le, massPerLength=man.rhoA, bendingStiffness=man.EI,
                 axialStiffness=man.EA, bendingDamping=0.0, axialDamping=0.0)
    for i in range(len(man.A)):
        rho, th, rho_d, th_d = man.chain_ik(i, 0.0)
        A, e, n = man.A[i], e2(th), n2(th)
        # cylinder: reference point A_i (fixed), angle theta_i, inertia I_c about A_i
        n_cyl = mbs.AddNode(NodeRigidBody2D(referenceCoordinates=[A[0], A[1], th],
                                            initialVelocities=[0.0, 0.0, th_d]))
        # (its translational mass never moves: any positive value, it has no effect)
        b_cyl = mbs.AddObject(RigidBody2D(mass=1.0, inertia=man.I_c, nodeNumber=n_cyl))
        fix(n_cyl, 0)
        fix(n_cyl, 1)
        # flexible link: straight, unstretched, rigid velocity field at t = 0
        nodes = []
        for j in range(n_el + 1):
            s = j * le
            pos = A + (rho + s) * e
            vel = rho_d * e + (rho + s) * th_d * n
            nodes.append(mbs.AddNode(NodePoint2DSlope1(
                referenceCoordinates=[pos[0], pos[1], e[0], e[1]],
                initialVelocities=[vel[0], vel[1], th_d * n[0], th_d * n[1]])))
        elems = [mbs.AddObject(ObjectANCFCable2D(nodeNumbers=[nodes[j], nodes[j + 1]], **cable))
                 for j in range(n_el)]
        # clamp on the massless slider: B_i on the cylinder axis, slope along it
        m_cyl = mbs.AddMarker(MarkerBodyRigid(bodyNumber=b_cyl, localPosition=[0.0, 0.0, 0.0]))
        m_b = mbs.AddMarker(MarkerBodyRigid(bodyNumber=elems[0], localPosition=[0.0, 0.0, 0.0]))
        mbs.AddObject(ObjectJointPrismatic2D(markerNumbers=[m_cyl, m_b], axisMarker0=[1.0, 0.0, 0.0],
                                             normalMarker1=[0.0, 1.0, 0.0], constrainRotation=True))
        # pin at C_i
        m_tip = mbs.AddMarker(MarkerBodyPosition(bodyNumber=elems[-1], localPosition=[le, 0.0, 0.0]))
        rc = man.r_pc * e2(man.phi[i])
        m_c = mbs.AddMarker(MarkerBodyPosition(bodyNumber=b_plat, localPosition=[rc[0], rc[1], 0.0]))
        mbs.AddObject(ObjectJointRevolute2D(markerNumbers=[m_tip, m_c]))
        if i == man.driven:
            # offset user functions, called by the solver at every Newton iteration: plain
            # math on floats (the rigid inverse kinematics of chain i, as in chain_ik)
            w, R, l_ = 2.0 * math.pi * man.f, man.R, man.l
            cx = man.centre[0] + man.r_pc * math.cos(man.phi[i] + man.phi_p) - A[0]
            cy = man.centre[1] + man.r_pc * math.sin(man.phi[i] + man.phi_p) - A[1]
            # rho_1 is prescribed through the coordinate k of B_1 = A_1 + rho_1 e(theta_1) along
            # which the cylinder axis has the larger component (x here: |cos theta_1| ~ 0.85)
            k = 0 if abs(e[0]) >= abs(e[1]) else 1
            trig_k = math.cos if k == 0 else math.sin
            ts = np.linspace(0.0, 1.0 / man.f, 400)
            if min(abs(trig_k(man.chain_ik(i, float(x))[1])) for x in ts) < 0.2:
                raise SystemExit("exudyn baseline: the driven cylinder turns too close to the "
                                 "direction normal to the constrained slider coordinate")
            th0, u0 = float(th), float(rho * e[k])  # theta_1(0), B_1[k](0) - A_1[k]
            cos, sin, atan2, hypot = math.cos, math.sin, math.atan2, math.hypot

            def uf_theta(mbs_, t, item, offset):  # theta_1(t) - theta_1(0)
                return atan2(cy + R * sin(w * t), cx + R * cos(w * t)) - th0

            def uf_b(mbs_, t, item, offset):  # B_1[k](t) - B_1[k](0)
                dx, dy = cx + R * cos(w * t), cy + R * sin(w * t)
                dist = hypot(dx, dy)
                return (dist - l_) * (dx if k == 0 else dy) / dist - u0

            fix(n_cyl, 2, uf_theta)   # theta_1(t)
            fix(nodes[0], k, uf_b)    # rho_1(t), through B_1[k](t) = A_1[k] + rho_1 e_k(theta_1)
        chains.append(dict(cyl=n_cyl, nodes=nodes, elems=elems))
    return n_plat, chains


def run(man: Manipulator, duration: float, step: float, n_el: int, rho_inf: float,
        sample: float, solver: str, check: bool = False,
        newton_rtol: float = 1e-8):
    SC = exu.SystemContainer()
    mbs = SC.AddSystem()
    n_plat, chains = build(mbs, man, n_el)
    s_p = mbs.AddSensor(SensorNode(nodeNumber=n_plat, storeInternal=True, writeToFile=False,
                                   outputVariableType=exu.OutputVariableType.Position))
    checks = {}
    if check:  # driven chain: cylinder angle and slider point B, to verify the driving
        ch = chains[man.driven]
        checks["theta"] = mbs.AddSensor(SensorNode(nodeNumber=ch["cyl"], storeInternal=True,
                                                   writeToFile=False,
                                                   outputVariableType=exu.OutputVariableType.Rotation))
        checks["B"] = mbs.AddSensor(SensorNode(nodeNumber=ch["nodes"][0], storeInternal=True,
                                               writeToFile=False,
                                               outputVariableType=exu.OutputVariableType.Position))
    mbs.Assemble()
    ss = exu.SimulationSettings()
    ti = ss.timeIntegration
    steps = int(round(duration / step))
    if abs(steps * step - duration) > 1e-9 * duration or abs(sample / step - round(sample / step)) > 1e-6:
        raise SystemExit("exudyn baseline: the step must divide the duration and the sample period")
    ti.numberOfSteps = steps
    ti.endTime = steps * step
    ti.verboseMode = int(os.environ.get("EXU_VERBOSE", "0"))
    ti.adaptiveStep = False
    ti.generalizedAlpha.spectralRadius = rho_inf
    ti.generalizedAlpha.computeInitialAccelerations = True
    ti.newton.relativeTolerance = newton_rtol
    # the residual has a round-off floor of ~1e-8 (axial force EA*eps of the stiff cable);
    # Exudyn's default absolute tolerance 1e-10 lies below it and stalls Newton at small steps
    ti.newton.absoluteTolerance = NEWTON_ATOL
    ss.solution.file.write = False
    ss.solution.sensors.writePeriod = sample
    ss.linearSolver.solverType = {"dense": exu.LinearSolverType.EXUdense,
                                  "sparse": exu.LinearSolverType.EigenSparse}[solver]
    ss.show.globalTimers = False
    t0 = time.perf_counter()
    ok = exu.SolveDynamic(mbs, ss, solverType=exu.DynamicSolverType.GeneralizedAlpha,
                          showHints=bool(ti.verboseMode), showCausingItems=True)
    solve_s = time.perf_counter() - t0
    if not ok:
        raise SystemExit("exudyn: SolveDynamic failed")
    data = mbs.GetSensorStoredData(s_p)
    t = data[:, 0]
    pd = man.p_des(t)
    dev = np.hypot(data[:, 1] - pd[:, 0], data[:, 2] - pd[:, 1])
    info = {}
    if check:  # theta_1 and rho_1 follow the rigid inverse kinematics of chain 1
        th = mbs.GetSensorStoredData(checks["theta"])[:, -1]
        B = mbs.GetSensorStoredData(checks["B"])[:, 1:3]
        ik = np.array([man.chain_ik(man.driven, float(x))[:2] for x in t])
        rho = np.hypot(*(B - man.A[man.driven]).T)
        info["max_theta1_error_rad"] = float(np.max(np.abs(th - ik[:, 1])))
        info["max_rho1_error_m"] = float(np.max(np.abs(rho - ik[:, 0])))
    return t, dev, solve_s, steps, info


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--duration", type=float, default=0.5, help="simulated time, s")
    ap.add_argument("--manipulator", default="3rpr", help="1rpr, 2rpr or 3rpr (msg_config/manipulators)")
    ap.add_argument("--config", default=None, help="path of a manipulator YAML (overrides --manipulator)")
    ap.add_argument("--elements", type=int, default=8, help="ANCF cable elements per flexible link")
    ap.add_argument("--step", type=float, default=None, help="time step, s (default: converged value)")
    ap.add_argument("--spectral-radius", type=float, default=DEFAULT_RHO_INF,
                    help="generalized-alpha spectral radius at infinity")
    ap.add_argument("--sample", type=float, default=1e-3, help="deviation sampling period, s")
    ap.add_argument("--solver", choices=("dense", "sparse"), default=DEFAULT_SOLVER)
    ap.add_argument("--newton-rtol", type=float, default=DEFAULT_NEWTON_RTOL,
                    help="Newton relative tolerance (Exudyn's scaled residual)")
    ap.add_argument("--series", action="store_true", help="also print the sampled deviation (mm)")
    ap.add_argument("--check", action="store_true",
                    help="also report how well theta_1, rho_1 follow the inverse kinematics")
    a = ap.parse_args(argv)
    path = a.config or os.path.join(REPO, "msg_config", "manipulators", f"{a.manipulator}.yaml")
    man = Manipulator(path)
    step = a.step if a.step is not None else DEFAULT_STEP
    t, dev, solve_s, steps, info = run(man, a.duration, step, a.elements, a.spectral_radius,
                                       a.sample, a.solver, a.check, a.newton_rtol)
    keep = t <= man.window + 1e-9
    out = {
        "engine": "exudyn", "version": exu.__version__, "manipulator": man.name,
        "duration_s": a.duration, "wall_s": round(process_elapsed(), 3),
        "solve_s": round(solve_s, 3), "import_s": round(_T_IMPORT1 - _T_IMPORT0, 3),
        "max_deviation_mm_0_100ms": round(float(dev[keep].max() * 1e3), 6),
        "mean_deviation_mm_0_100ms": round(float(np.trapezoid(dev[keep], t[keep])
                                                 / (t[keep][-1] - t[keep][0]) * 1e3), 6),
        "max_deviation_mm_whole_run": round(float(dev.max() * 1e3), 6),
        "elements_per_link": a.elements, "step_s": step, "steps": steps,
        "spectral_radius": a.spectral_radius, "newton_rtol": a.newton_rtol, "linear_solver": a.solver,
        "samples": int(t.size), "sample_s": a.sample,
        "cpu_s": round(sum(resource.getrusage(resource.RUSAGE_SELF)[:2]), 3),
    }
    out.update(info)
    if a.series:
        out["t_s"] = [round(float(x), 6) for x in t]
        out["deviation_mm"] = [round(float(x) * 1e3, 6) for x in dev]
    print(json.dumps(out))


if __name__ == "__main__":
    main()
