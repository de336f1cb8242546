"""Support reactions: the force every support (anchor, TOG 2020 E_a) exerts on the grid.

    R = -dE_a/dq = 2 l1 (q_a - q)   (N)

At an equilibrium the reactions balance the external loads: sum R = -m g (zero without gravity).
"""

from __future__ import annotations

import numpy as np

from .connections import end_kinematics
from .energy import frame_at


def support_reactions(system, z: np.ndarray, frames) -> np.ndarray:
    """(k, 3) force (N) each support exerts on the grid in state ``z`` (reference frames
    ``frames``, a :class:`~egg.sim.energy.FrameState`): R = -dE_a/dq = 2 l1 (q_a - q). At an
    equilibrium they balance the weight: sum R = -m g (zero without gravity)."""
    anc = system.anchors
    if len(anc["end"]) == 0:
        return np.zeros((0, 3))
    k = end_kinematics(system, z, frame_at(system, z, frames), anc["end"])
    hp = anc["has_point"][:, None].astype(float)
    return 2 * anc["lambda1"][:, None] * (anc["point"] - k["q"]) * hp
