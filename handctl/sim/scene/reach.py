"""Reach-to-grasp trials: minimum-jerk wrist paths with aperture pre-shaping and a grasp.

A trial carries the palm from a start pose to a grasp pose along a straight line with the
minimum-jerk profile ``s = 10 tau^3 - 15 tau^4 + 6 tau^5`` (Flash & Hogan 1985). The hand
opens to its maximum aperture at about two thirds of the reach (Hu et al. 2005), and the
fingers start closing with the low-velocity phase at about 75 % of the movement time
(Jeannerod 1984), ending on the contacts found by :func:`~.contact.close_fingers`.
Trials are planned by :func:`~.planner.plan_reach`.

The three postures differ in the hand-object relation that the P2GI decoder learns
(seed 000): a **power** grasp brings the palm almost onto the object (palm leads, the
object ends against the palm and the fingers wrap it); a **precision** pinch leads with
the fingertips, the palm stays back and the thumb opposes the index; a **lateral** pinch
turns the palm down and presents the radial side of the curled index, onto which the thumb
pad closes. A subject (seeded) has a style: approach azimuth and elevation offsets, reach
speed, final palm gap, grasp-site offsets and aperture overshoot; each trial varies it a
little.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ...hands.frames import quat_from_matrix
from ...hands.postures import GraspPosture
from .contact import Contact
from .shapes import SceneObject

if TYPE_CHECKING:
    from .scene import Scene

__all__ = ["GraspPosture", "SubjectStyle", "ReachTrial", "minimum_jerk", "P2GI_TASKS"]

F = NDArray[np.float64]


#: (object, posture) of the 16 training tasks: every posture on the cylinders and the plate
#: except lateral on the thick cylinder and precision on it; power and precision on spheres
#: (our reading of seed 000's Fig. 4, whose text names only the thick-cylinder exclusion).
P2GI_TASKS: tuple[tuple[str, GraspPosture], ...] = tuple(
    [(o, GraspPosture.POWER) for o in ("SS", "MS", "LS", "SC", "MC", "LC", "PL")]
    + [(o, GraspPosture.PRECISION) for o in ("SS", "MS", "LS", "SC", "MC", "PL")]
    + [(o, GraspPosture.LATERAL) for o in ("SC", "MC", "PL")])


def minimum_jerk(tau: F | float) -> F:
    """Minimum-jerk progress 0..1 for normalised time ``tau`` (clipped to 0..1)."""
    x = np.clip(np.asarray(tau, dtype=np.float64), 0.0, 1.0)
    return np.asarray(x**3 * (10.0 - 15.0 * x + 6.0 * x * x))


def _minimum_jerk_1(tau: float) -> float:
    """:func:`minimum_jerk` of one number, on Python floats (the same IEEE operations in
    the same order, without a 0-d array per operation: the wrist path is asked for it
    several times per simulated step)."""
    x = min(max(float(tau), 0.0), 1.0) if tau == tau else float(tau)  # NaN stays NaN, as np.clip
    return x**3 * (10.0 - 15.0 * x + 6.0 * x * x)


@dataclass(frozen=True)
class SubjectStyle:
    """How one (simulated) subject reaches; :meth:`draw` makes one from a seed.

    :ivar azimuth_deg: offset of the approach azimuth, deg.
    :ivar elevation_deg: power grasps: how steeply the approach line descends onto the
        object beyond 3 deg (its magnitude is used), deg.
    :ivar pitch_deg: extra palm pitch, deg.
    :ivar reach_s: reach duration (wrist movement time), s.
    :ivar palm_gap_m: power grasp: final gap between palm and object, m.
    :ivar site_offset_m: (3,) offset of the grasp site on the object (world), m.
    :ivar depth_m: precision/lateral: how deep the object sits between the digits, m.
    :ivar aperture: 0..1, how far toward the widest pre-shape the hand opens.
    :ivar distance_m: length of the reach, m.
    """

    azimuth_deg: float = 0.0
    elevation_deg: float = 0.0
    pitch_deg: float = 0.0
    reach_s: float = 1.6
    palm_gap_m: float = 0.008
    site_offset_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    depth_m: float = 0.0
    aperture: float = 0.85
    distance_m: float = 0.3

    @classmethod
    def draw(cls, subject: int, trial: int = 0, *, seed: int = 0) -> SubjectStyle:
        """Subject ``subject``'s style (fixed by ``seed`` and ``subject``) plus trial ``trial``'s
        small variation around it."""
        base = np.random.default_rng(np.random.SeedSequence([seed, 0x5B, subject]))
        jit = np.random.default_rng(np.random.SeedSequence([seed, 0x7A, subject, trial]))
        azimuth, elevation, pitch = (float(base.normal(0, 10)), float(base.normal(0, 6)), float(base.normal(0, 6)))
        reach, gap = float(base.uniform(1.3, 1.9)), float(base.uniform(0.004, 0.015))
        site = base.normal(0, 0.006, 3)
        depth, aperture, distance = float(base.normal(0, 0.004)), float(base.uniform(0.7, 1.0)), float(base.uniform(0.25, 0.35))
        site_t = site + jit.normal(0, 0.003, 3)
        return cls(
            azimuth_deg=azimuth + float(jit.normal(0, 4)),
            elevation_deg=elevation + float(jit.normal(0, 3)),
            pitch_deg=pitch + float(jit.normal(0, 3)),
            reach_s=float(np.clip(reach * jit.normal(1, 0.06), 1.0, 2.4)),
            palm_gap_m=float(np.clip(gap + jit.normal(0, 0.002), 0.002, 0.02)),
            site_offset_m=(float(site_t[0]), float(site_t[1]), float(site_t[2])),
            depth_m=depth + float(jit.normal(0, 0.002)),
            aperture=float(np.clip(aperture + jit.normal(0, 0.05), 0.5, 1.0)),
            distance_m=distance + float(jit.normal(0, 0.02)),
        )


@dataclass(frozen=True, eq=False)
class ReachTrial:
    """One reach-to-grasp: call :meth:`wrist_path` and :meth:`joints` with a time in s.

    :ivar t0: s, when the reach starts. :ivar reach_s: wrist movement time, s.
    :ivar close_s: finger closing time from the start of closure, s.
    """

    posture: GraspPosture
    obj: SceneObject
    style: SubjectStyle
    rot: F  # (3, 3) palm orientation (constant through the reach)
    start_m: F
    grasp_m: F
    q_rest: F
    q_aperture: F
    q_grasp: F
    contacts: tuple[Contact, ...]
    t0: float = 0.0
    reach_s: float = 1.6
    close_s: float = 0.5
    hold_s: float = 0.4
    table_clear: bool = True
    _quat: F = field(default_factory=lambda: np.zeros(4))  # set from rot after construction
    _closing: tuple[F, F] | None = None
    _travel: F = field(default_factory=lambda: np.zeros(3), repr=False)  # grasp_m - start_m, set after construction

    def __post_init__(self) -> None:
        object.__setattr__(self, "_quat", quat_from_matrix(self.rot))
        object.__setattr__(self, "_travel", self.grasp_m - self.start_m)

    @property
    def duration_s(self) -> float:
        """Start of the reach to the end of the hold, s."""
        return self.reach_s * 0.75 + self.close_s + self.hold_s

    @property
    def close_start_s(self) -> float:
        return self.t0 + 0.75 * self.reach_s

    def wrist_path(self, t: float) -> tuple[F, F]:
        """``(position_m, orientation_xyzw)`` of the palm frame at ``t`` s (world)."""
        s = _minimum_jerk_1((t - self.t0) / self.reach_s)
        return self.start_m + s * self._travel, self._quat

    def grasp_phase(self, t: float) -> float:
        """0 fully open .. 1 closed on the object (the P2GI grasp phase variable)."""
        return _minimum_jerk_1((t - self.close_start_s) / self.close_s)

    def joints(self, t: float) -> F:
        """(16,) joint angles at ``t`` s: rest -> max aperture at 2/3 of the reach, held,
        then closing onto the contacts from 75 % of the reach."""
        u = (t - self.t0) / self.reach_s
        if t < self.close_start_s:
            a = float(minimum_jerk(u / (2.0 / 3.0)))
            return np.asarray(self.q_rest + a * (self.q_aperture - self.q_rest))
        c = self.grasp_phase(t)
        if self._closing is not None and c < 1.0:
            # per-finger progress held back while the still-moving hand would push a
            # closing finger into the object (see _schedule_closure)
            times, prog = self._closing
            cf = np.array([np.interp(t, times, prog[:, f]) for f in range(4)])
            c_j = np.repeat(np.minimum(cf, c), 4)
        else:
            c_j = np.full(16, c)
        return np.asarray(self.q_aperture + c_j * (self.q_grasp - self.q_aperture))

    def play(self, scene: Scene) -> None:
        """Drive ``scene`` (and its world's wrist path) with this trial."""
        if scene.world is not None:
            scene.world.wrist_path = self.wrist_path
        scene.script = self.joints
