"""Planar forward kinematics of one 3-R finger with a round tip.

This is the controller's *own* model of the fingers (the paper's model-free claim, Remark 1):
link lengths, base positions and the undeformed tip radius. It knows nothing of the object or of
contact. Convention (docs/design.md §3): frame {P} at finger 1's base, x right, y along the fingers,
angles counter-clockwise; at q = 0 a finger points along +y, so link j points along
θ_j = π/2 + Σ_{k≤j} q_k, and φ = Σ q is the world angle of the distal link (tip frame x-axis
R(φ) x̂ points right when the finger is straight).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class FingerKinematics:
    """Kinematic constants of one finger.

    Attributes:
        base: (x, y) of joint 1 in {P}, m.
        lengths: the three link lengths, m; the tip circle's centre is at the end of link 3.
    """

    base: tuple[float, float]
    lengths: tuple[float, float, float]

    def tip(self, q: np.ndarray) -> tuple[np.ndarray, float]:
        """Returns (p_t, φ): the tip centre in {P} and the distal-link angle."""
        theta = np.pi / 2 + np.cumsum(q)
        L = np.asarray(self.lengths)
        p = np.asarray(self.base, dtype=float) + np.array(
            [np.dot(L, np.cos(theta)), np.dot(L, np.sin(theta))]
        )
        return p, float(theta[-1] - np.pi / 2)

    def tips(self, Q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`tip` of each row of Q (N, 3): (p_t (N, 2), φ (N,))."""
        theta = np.pi / 2 + np.cumsum(np.atleast_2d(Q), axis=1)
        L = np.asarray(self.lengths, float)
        p = np.asarray(self.base, dtype=float) + np.stack(
            [np.cos(theta) @ L, np.sin(theta) @ L], axis=1)
        return p, theta[:, -1] - np.pi / 2

    def joint_positions(self, q: np.ndarray) -> np.ndarray:
        """Returns the (4, 2) positions of joints 1..3 and the tip centre."""
        theta = np.pi / 2 + np.cumsum(q)
        L = np.asarray(self.lengths)
        steps = np.stack([L * np.cos(theta), L * np.sin(theta)], axis=1)
        return np.vstack([np.asarray(self.base, dtype=float), self.base + np.cumsum(steps, 0)])

    def jacobian(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Returns (J_v, J_ω): ṗ_t = J_v q̇ (2×3) and φ̇ = J_ω q̇ (1×3), eq. (6)."""
        theta = np.pi / 2 + np.cumsum(q)
        L = np.asarray(self.lengths)
        dx = -L * np.sin(theta)
        dy = L * np.cos(theta)
        # Column k sums the links from k outward.
        Jv = np.vstack([np.cumsum(dx[::-1])[::-1], np.cumsum(dy[::-1])[::-1]])
        return Jv, np.ones((1, 3))

    def inverse(self, p_t: np.ndarray, phi: float, elbow: int) -> np.ndarray:
        """Joint angles that put the tip centre at p_t with distal angle φ.

        Args:
            p_t: desired tip centre in {P}.
            phi: desired distal-link angle (rad).
            elbow: +1 or -1, the sign of q2 (which of the two 2-R solutions).

        Raises:
            ValueError: when the pose is out of the finger's reach.
        """
        L1, L2, L3 = self.lengths
        d3 = np.array([np.cos(np.pi / 2 + phi), np.sin(np.pi / 2 + phi)])
        w = np.asarray(p_t, dtype=float) - L3 * d3 - np.asarray(self.base, dtype=float)
        r2 = float(w @ w)
        c2 = (r2 - L1**2 - L2**2) / (2 * L1 * L2)
        if not -1.0 <= c2 <= 1.0:
            raise ValueError(
                f"the wrist point is {np.sqrt(r2) * 1e3:.1f} mm from the finger base; a finger "
                f"reaches {abs(L1 - L2) * 1e3:.1f}..{(L1 + L2) * 1e3:.1f} mm"
            )
        q2 = elbow * np.arccos(c2)
        # Angle of w measured from +y (the q = 0 direction).
        a = np.arctan2(w[1], w[0]) - np.pi / 2
        q1 = a - np.arctan2(L2 * np.sin(q2), L1 + L2 * np.cos(q2))
        q3 = phi - q1 - q2
        return np.array([q1, q2, q3])


def finger_models(s) -> tuple[FingerKinematics, FingerKinematics]:
    """The two fingers of a Scenario `s` (finger 1 at x = 0, finger 2 at x = fingers.spacing)."""
    L = tuple(s.fingers.lengths)
    return FingerKinematics((0.0, 0.0), L), FingerKinematics((s.fingers.spacing, 0.0), L)
