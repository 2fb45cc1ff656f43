"""Plant backends. Each one adds the fingers and the object to a DiagramBuilder and exports the
same ports, so the controller, loggers, metrics and plots never know which one runs.

Port layout (all vectors, SI units, frame {P}):
    finger_state (12): [q11, q12, q13, q21, q22, q23, q̇11, ..., q̇23]
    object_state (6):  [x_o, y_o, θ_o, ẋ_o, ẏ_o, θ̇_o] (object COM and angle)
    contacts (14):     per tip i = 1, 2, CONTACT_FIELDS (7 numbers), tip 1 first
    torque input (6):  joint torques [u1; u2]
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

# One contact sample per tip: normal force f_i (N, ≥ 0, along n_i on the object), tangential
# force λ_i (N, along t_i = R(90°) n_i on the object), contact point c_i (m), inward object
# normal n_i (unit), tip deformation Δx_i (m, undeformed-sphere penetration).
CONTACT_FIELDS = ("f", "lambda", "cx", "cy", "nx", "ny", "dx")
CONTACT_SIZE = len(CONTACT_FIELDS)


@dataclass
class PlantHandles:
    """What a backend gives the rest of the diagram.

    Attributes:
        torque_input: the six joint torques to apply.
        implicit_damping: True when the plant integrates the controller's -k_v q̇ itself (then
            the controller's `torque_without_damping` output feeds `torque_input`).
        finger_state, object_state, contacts: output ports, layout above.
        static_normal_forces: (root diagram context, q (6), x_o (3)) -> (F1, F2), each tip's
            normal force at rest in that pose, as this backend's contact model gives it (used by
            the initial-state solver to hit the requested initial force); it may leave that
            pose set in the context.
        set_state: (root diagram context, q (6), v (6), x_o (3), v_o (3)) -> None.
        extra: backend-specific output ports to log, by name (e.g. "energy").
        plant, scene_graph: the MultibodyPlant and SceneGraph, where the backend has them.
    """

    torque_input: object
    implicit_damping: bool
    finger_state: object
    object_state: object
    contacts: object
    static_normal_forces: Callable[[object, np.ndarray, np.ndarray], tuple[float, float]]
    set_state: Callable
    extra: dict = field(default_factory=dict)
    plant: object = None
    scene_graph: object = None
