"""Where everything sits in the coordinate vector X and the constraint rows, and the names of
the coordinates: the one place of this arithmetic on the Python side (kernel.h holds the C
side's).

X = [rho_1..n, theta_1..n, x_p, y_p, phi_p, eta_11..eta_1r, .., eta_nr]. The joints, as
/rpr/joint_states and actuation.joints name them, are rho_1..n, theta_1..n, phi_p. Plain
arithmetic on n and r: no numpy, no manipulator, so every module (params too) can use it.
"""
from __future__ import annotations

from dataclasses import dataclass

from ..errors import ParameterError

PLATFORM_JOINT = "phi_p"  # the platform angle, driven by Eq (25)
BASE_FRAME = "base"       # the root frame of the robot (URDF, TF) and of every header


@dataclass(frozen=True)
class Layout:
    """Index layout of X for n chains and r modes, and of the constraint rows (2n closure
    rows, Eqs 18-19, then the actuation's `driving` rows: three for the prescribed drive of
    Eqs 23-25, _clib.ACTUATION_ROWS for the others)."""
    n: int
    r: int
    driving: int = 3

    @property
    def size(self) -> int:
        """Length of X: 2n + 3 rigid coordinates and n r modal ones."""
        return 2 * self.n + 3 + self.n * self.r

    @property
    def rigid(self) -> slice:
        """rho, theta of every chain and the platform pose: as many as constraint rows."""
        return slice(0, 2 * self.n + 3)

    @property
    def flexible(self) -> slice:
        """All the eta_ij, link by link."""
        return slice(2 * self.n + 3, self.size)

    @property
    def constraints(self) -> int:
        """Constraint rows: 2n closure rows and the driving ones."""
        return 2 * self.n + self.driving

    @property
    def closure_rows(self) -> slice:
        """Rows of the closure constraints, Eqs (18)-(19)."""
        return slice(0, 2 * self.n)

    @property
    def driving_rows(self) -> slice:
        """Rows of the driving constraints (prescribed: on rho_d, theta_d, phi_p; their
        multipliers are the actuator force, the actuator torque and the torque holding
        phi_p)."""
        return slice(2 * self.n, 2 * self.n + self.driving)

    def rho(self, i: int) -> int:
        """Index of rho_(i+1) in X (chain i, 0-based)."""
        return i

    def theta(self, i: int) -> int:
        """Index of theta_(i+1) in X (chain i, 0-based)."""
        return self.n + i

    @property
    def platform(self) -> slice:
        """x_p, y_p, phi_p in X."""
        return slice(2 * self.n, 2 * self.n + 3)

    def eta(self, i: int) -> slice:
        """eta_(i+1)1..eta_(i+1)r of link i (0-based) in X."""
        start = 2 * self.n + 3 + i * self.r
        return slice(start, start + self.r)

    @property
    def joint_names(self) -> tuple[str, ...]:
        """The joints as named on /rpr/joint_states: rho_1..rho_n, theta_1..theta_n, phi_p."""
        chains = range(1, self.n + 1)
        return (tuple(f"rho_{i}" for i in chains) + tuple(f"theta_{i}" for i in chains)
                + (PLATFORM_JOINT,))

    @property
    def joints(self) -> tuple[int, ...]:
        """Where those joints sit in X (rho_i -> i-1, theta_i -> n+i-1, phi_p -> 2n+2)."""
        return (tuple(self.rho(i) for i in range(self.n))
                + tuple(self.theta(i) for i in range(self.n)) + (self.platform.stop - 1,))

    def joint_indices(self, names, what: str = "joints") -> tuple[int, ...]:
        """Indices in X of joints given by name; an unknown or repeated name is a
        ParameterError naming it (what: where the names come from)."""
        known = self.joint_names
        index = dict(zip(known, self.joints))
        seen = set()
        for name in names:
            if name not in index:
                raise ParameterError(f"{what}: unknown joint {name!r} (known: {', '.join(known)})")
            if name in seen:
                raise ParameterError(f"{what}: joint {name!r} is named twice")
            seen.add(name)
        return tuple(index[name] for name in names)

    @property
    def modal_names(self) -> tuple[str, ...]:
        """The modal coordinates as named on /rpr/modal_states: eta_i_j, link by link."""
        return tuple(f"eta_{i}_{j}" for i in range(1, self.n + 1) for j in range(1, self.r + 1))
