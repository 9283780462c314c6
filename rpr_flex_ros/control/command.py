"""An effort command by joint name -> the effort vector of the actuated joints (m.actuated
order), checked: every actuated joint once, nothing else, finite values. Shared by the
simulator node (/rpr/effort_command) and anything else that takes named efforts."""
from __future__ import annotations

import math

import numpy as np

from ..errors import ParameterError
from ..model.layout import Layout
from ..model.params import Manipulator


def effort_vector(m: Manipulator, names, efforts) -> np.ndarray:
    """Efforts in m.actuated order from (names, values) in any order; ParameterError naming
    the first unknown, repeated, non-actuated or missing joint, or non-finite value."""
    names, efforts = list(names), list(efforts)
    if len(names) != len(efforts):
        raise ParameterError(f"effort command: {len(names)} names but {len(efforts)} efforts")
    Layout(m.n, m.r).joint_indices(names, "effort command")  # unknown or repeated names
    actuated = m.actuated
    for name, value in zip(names, efforts):
        if name not in actuated:
            raise ParameterError(f"effort command: joint {name!r} is not actuated "
                                 f"(actuated: {', '.join(actuated)})")
        if not math.isfinite(value):
            raise ParameterError(f"effort command: {name} = {value} must be finite")
    missing = [a for a in actuated if a not in names]
    if missing:
        raise ParameterError(f"effort command: no effort for {', '.join(missing)}")
    by_name = dict(zip(names, efforts))
    return np.array([by_name[a] for a in actuated], float)
