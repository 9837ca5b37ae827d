"""Finger path planning (seed 000, section II-F) and the decision-based velocity ramp.

Each posture is a straight line in joint space per finger, from the widest pre-shape to a
fully closed shape (:data:`POSTURE_PATHS`; index, middle, ring, thumb; Allegro joint
order). Along it, the planner knows where each finger's links and fingertip go (forward
kinematics of the hand description, tabulated once per posture at :data:`PATH_SAMPLES`
points). Given the tracked object — centre (hand frame), size and, for an elongated cloud,
its axis — it models the object as a ball or a rod of that diameter and, per finger:

* **contact**: the first closure at which a link or the fingertip touches the estimated
  surface; that point is the finger's planned contact, so contacts sit around the
  estimated centre;
* **aperture**: the last closure before contact that leaves ``aperture_margin_m`` of
  clearance (the hand opens as much as the object's estimated size asks, no more);
* **target**: contact plus ``squeeze`` of the closing path (the grip presses), and at
  least as far as the closure that would put the finger ``press_depth_m`` inside the
  estimated surface: the tracked centre and size carry errors of several millimetres,
  and a finger commanded only just past the estimated surface stops short of a real
  surface that lies a little further. Commanding a position-controlled finger beyond
  the contact only makes it press (the fingers stop at the object); the aperture, not
  the target, keeps the hand from hitting the object.

The planned closing runs from the aperture to the target; the grasp phase 0..1 (driven by
the user's EMG) is the progress along it.

The velocity ramp follows the decision-based velocity ramp of Simon et al. (2011) that
seed 000 applies (its Supplementary Note 4): the closing speed is scaled by
``min(1, n / ramp_decisions)`` where ``n`` counts consecutive identical posture
decisions, so a decision that flips slows the hand right down and a steady one lets it
close at full speed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import ConfigError
from ..hands import GraspPosture, HandDescription
from .rod import minus_along

__all__ = ["FingerPlanner", "GraspPlan", "VelocityRamp", "POSTURE_PATHS", "PATH_SAMPLES"]

F = NDArray[np.float64]
PATH_SAMPLES = 41


def _q(rows: list[list[float]]) -> F:
    return np.array(rows, dtype=np.float64).ravel()


#: per posture: (widest pre-shape, fully closed) joint vectors, rad. Fingers
#: [abduction, mcp, pip, dip]; thumb [rotation, abduction, mcp, ip]. Fingers a posture does
#: not use are curled out of the way and do not move (same value at both ends).
POSTURE_PATHS: dict[GraspPosture, tuple[F, F]] = {
    GraspPosture.POWER: (_q([[0, 0.05, 0.1, 0.05]] * 3 + [[1.35, 0.0, 0.0, 0.0]]),
                         _q([[0, 1.61, 1.709, 1.618]] * 3 + [[1.35, 1.0, 1.644, 1.719]])),
    GraspPosture.PRECISION: (_q([[0, 0.6, -0.174, -0.2], [0, 1.2, 1.2, 1.0], [0, 1.3, 1.3, 1.1],
                                 [1.396, -0.025, -0.2, -0.162]]),
                             _q([[0, 1.61, 0.35, 0.2], [0, 1.2, 1.2, 1.0], [0, 1.3, 1.3, 1.1],
                                 [1.396, -0.025, 1.2, 0.3]])),
    GraspPosture.LATERAL: (_q([[0, 1.525, 1.134, 1.0], [0, 1.4, 1.4, 1.2], [0, 1.4, 1.4, 1.2],
                               [0.263, 0.0, 0.0, -0.1]]),
                           _q([[0, 1.525, 1.134, 1.0], [0, 1.4, 1.4, 1.2], [0, 1.4, 1.4, 1.2],
                               [0.263, 1.163, 1.644, 0.6]])),
}


@dataclass(frozen=True, eq=False)
class GraspPlan:
    """A planned closing for one posture.

    :ivar posture: the posture planned for.
    :ivar q_open: (M,) joints at the planned aperture, rad.
    :ivar q_target: (M,) joints at the planned end of closing, rad.
    :ivar contacts_hand_m: (4, 3) each finger's planned contact point (hand frame, m);
        ``nan`` for a finger that does not reach the object.
    :ivar closure_at_contact: (4,) where along its path each finger touches (0..1; 1 when
        it does not).
    """

    posture: GraspPosture
    q_open: F
    q_target: F
    contacts_hand_m: F
    closure_at_contact: F

    def joints_at(self, phase: float) -> F:
        """Joints at grasp phase ``phase`` (0 aperture .. 1 target), rad."""
        s = min(max(float(phase), 0.0), 1.0)  # np.clip's result on a scalar, nan included
        q = self.q_open + s * (self.q_target - self.q_open)
        # never past either end by a rounding error (the ends are within the joint limits)
        return np.minimum(np.maximum(q, np.minimum(self.q_open, self.q_target)), np.maximum(self.q_open, self.q_target))


class FingerPlanner:
    """Contacts, aperture and closing path per posture for a tracked object.

    :param hand: the hand (its kinematics are tabulated along every posture path).
    :param aperture_margin_m: clearance left between the open fingers and the estimated surface, m.
    :param squeeze: closing beyond the planned contact, in units of the finger's path (0..1).
    :param press_depth_m: the target closes at least until the finger would be this deep
        inside the estimated surface, m (covers the estimate's error).
    """

    def __init__(self, hand: HandDescription, *, aperture_margin_m: float = 0.02, squeeze: float = 0.06,
                 press_depth_m: float = 0.012) -> None:
        self.hand = hand
        self.aperture_margin_m = float(aperture_margin_m)
        self.squeeze = float(squeeze)
        self.press_depth_m = float(press_depth_m)
        kin = hand.kinematics
        self._c = np.linspace(0.0, 1.0, PATH_SAMPLES)
        self._paths: dict[GraspPosture, tuple[F, F]] = {}
        self._probes: dict[GraspPosture, F] = {}
        r_link, r_tip = kin.link_half_thickness_m, kin.tip_radius_m
        # probes per finger: mid-points of links 1..3 and the fingertip centre
        self._radii = np.array([r_link, r_link, r_link, r_tip])
        self._span: dict[GraspPosture, tuple[F, F, F]] = {}
        self._probes_c: dict[GraspPosture, F] = {}
        self._probes_pk: dict[GraspPosture, F] = {}
        for posture, (q0, q1) in POSTURE_PATHS.items():
            lo, hi = kin.clamp(q0), kin.clamp(q1)
            self._paths[posture] = (lo, hi)
            self._span[posture] = (hi - lo, np.minimum(lo, hi), np.maximum(lo, hi))
            qs = lo[None, :] + self._c[:, None] * (hi - lo)[None, :]
            fr = kin.forward(qs)
            pos = fr.pos  # (K, 4, 5, 3)
            probes = np.stack([0.5 * (pos[:, :, 1] + pos[:, :, 2]), 0.5 * (pos[:, :, 2] + pos[:, :, 3]),
                               0.5 * (pos[:, :, 3] + pos[:, :, 4]), pos[:, :, 4]], axis=2)  # (K, 4, 4, 3)
            self._probes[posture] = probes
            # component by component, probe-major (3, P, K, 4): the ball case's arithmetic on
            # contiguous blocks, the minimum over probes along the first axis
            self._probes_c[posture] = np.ascontiguousarray(probes.transpose(3, 2, 0, 1))
            self._probes_pk[posture] = np.ascontiguousarray(probes.transpose(2, 0, 1, 3))  # (P, K, 4, 3)
        self._c_list: list[float] = self._c.tolist()
        self._radii_c = self._radii[:, None, None]
        self._thresholds = np.array([0.0, -self.press_depth_m])[:, None, None]

    def path(self, posture: GraspPosture) -> tuple[F, F]:
        """The posture's (widest, closed) joint vectors, within the hand's limits, rad."""
        return self._paths[GraspPosture(posture)]

    def plan(self, posture: GraspPosture | str, centre_hand_m: ArrayLike, size_m: float,
             axis_hand: ArrayLike | None = None, half_length_m: float = math.inf,
             plane_axis_hand: ArrayLike | None = None, plane_half_m: float = math.inf) -> GraspPlan:
        """Plan the closing onto an object of diameter ``size_m`` at ``centre_hand_m``
        (hand frame, m), a rod along ``axis_hand`` when given (a capsule reaching
        ``half_length_m`` either side of the centre, :mod:`handctl.p2gi.rod`), a slab when
        ``plane_axis_hand`` (orthogonal to the axis) and its ``plane_half_m`` are given too,
        else a ball."""
        # Element-wise arithmetic (exact in any layout) on probes stored component by
        # component; the product with a rod's axis keeps the straightforward version's
        # shapes (a BLAS product rounds by its own order). The per-finger search and
        # interpolation run on Python floats, which round exactly as numpy's float64
        # scalars (IEEE double, one operation at a time).
        p = posture if type(posture) is GraspPosture else GraspPosture(posture)
        c = np.asarray(centre_hand_m, dtype=np.float64)
        cx, cy, cz = c.tolist()
        pc = self._probes_c[p]
        rx, ry, rz = pc[0] - cx, pc[1] - cy, pc[2] - cz  # (P, K, 4) each, contiguous
        if axis_hand is not None:
            a = np.asarray(axis_hand, dtype=np.float64)
            # np.linalg.norm of a vector is sqrt(dot(a, a))
            a = a / (math.sqrt(float(a.dot(a))) or 1.0)
            # the projection on the axis is the straightforward ``rel @ a`` on (K, 4, P, 3),
            # taken as one (P * K * 4, 3) product over the same rows in probe-major order
            # (the same 3-term dot per row: checked bit for bit in
            # tests/p2gi/test_speed_exact.py); then each component minus its part along the
            # axis, element by element
            rel = self._probes_pk[p] - c  # (P, K, 4, 3): the straightforward rel, probe-major
            proj_c = (rel.reshape(-1, 3) @ a).reshape(rel.shape[:-1])  # (P, K, 4)
            if half_length_m < math.inf:  # a capsule: the nearest point of a finite segment
                proj_c = np.clip(proj_c, -half_length_m, half_length_m)
            ax_, ay_, az_ = a.tolist()
            rx = rx - proj_c * ax_
            ry = ry - proj_c * ay_
            rz = rz - proj_c * az_
            if plane_axis_hand is not None:  # a slab: the same again along the second axis (rod.py)
                rx, ry, rz = minus_along(rx, ry, rz, plane_axis_hand, plane_half_m)
        size = max(float(size_m), 0.0)
        # np.linalg.norm(rel, axis=-1) is sqrt(add.reduce(rel * rel)), which adds the three
        # squares left to right
        clearance = np.sqrt((rx * rx + ry * ry) + rz * rz) - 0.5 * size - self._radii_c  # (P, K, 4)
        gap = np.minimum.reduce(clearance, axis=0)  # (K, 4) per finger
        below = gap <= self._thresholds  # (2, K, 4): touching, and pressed in by press_depth_m
        first = below.argmax(axis=1).tolist()
        reached = below.any(axis=1).tolist()
        cs = self._c_list
        margin = self.aperture_margin_m
        closure = [1.0] * 4
        c_open = [0.0] * 4
        hit = reached[0]
        contacts = [[math.nan] * 3 for _ in range(4)]
        for f in range(4):
            if not hit[f]:  # never reaches the object: open widest, close fully (out of the way)
                continue
            k = first[0][f]
            row = clearance[:, k, f].tolist()
            j = row.index(min(row))  # np.argmin: the first of the smallest
            r1 = [float(rx[j, k, f]), float(ry[j, k, f]), float(rz[j, k, f])]
            g = gap[: k + 1, f].tolist()
            if k == 0:
                ck, w = 0.0, 1.0
                r = r1
            else:  # linear interpolation of the touching instant between samples
                g0, g1 = g[k - 1], g[k]
                w = g0 / (g0 - g1)
                ck = cs[k - 1] + (cs[k] - cs[k - 1]) * w
                r0 = [float(rx[j, k - 1, f]), float(ry[j, k - 1, f]), float(rz[j, k - 1, f])]
                r = [r0[i] + w * (r1[i] - r0[i]) for i in range(3)]
            closure[f] = ck
            # the touching probe's direction from the centre (or axis), interpolated to the
            # touching instant; the contact is where that direction meets the surface
            pr = pc[:, j, k, f].tolist()
            n = math.sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2]) or 1.0
            contacts[f] = [(pr[i] - r1[i]) + r[i] / n * 0.5 * size for i in range(3)]
            i = k
            while i >= 0 and not g[i] >= margin:  # the last sample before contact with the margin free
                i -= 1
            c_open[f] = cs[i] if i >= 0 else 0.0
        # the target closure per finger on Python floats (np.minimum / np.maximum of the same
        # non-nan values), each repeated over the finger's four joints; both joint vectors
        # from one (2, M) array: the same element-wise operations as one vector at a time
        squeeze = self.squeeze
        c_target = [min(max(closure[f] + squeeze, cs[first[1][f]] if reached[1][f] else 1.0), 1.0)
                    if hit[f] else 1.0 for f in range(4)]
        lo, _ = self._paths[p]
        span, box_lo, box_hi = self._span[p]
        ends = np.array([[x for x in c_open for _ in range(4)], [x for x in c_target for _ in range(4)]])
        q = np.minimum(np.maximum(lo + ends * span, box_lo), box_hi)
        q_open, q_target = q[0], q[1]
        closure_a = np.array(closure)
        return GraspPlan(p, q_open, q_target, np.array(contacts), closure_a)


class VelocityRamp:
    """Decision-based velocity ramp (Simon et al. 2011): speed gain 0..1.

    :param ramp_decisions: consecutive identical decisions to reach full speed (>= 1).
    """

    def __init__(self, ramp_decisions: int = 8) -> None:
        if ramp_decisions < 1:
            raise ConfigError(f"ramp_decisions must be >= 1, got {ramp_decisions}")
        self.ramp_decisions = int(ramp_decisions)
        self.reset()

    def reset(self) -> None:
        self._last: object = None
        self._count = 0

    def update(self, decision: object) -> float:
        """Register one decision; returns the speed gain for this step."""
        self._count = self._count + 1 if decision == self._last else 1
        self._last = decision
        return min(1.0, self._count / self.ramp_decisions)
