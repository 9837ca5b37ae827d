"""A seeded simulated subject for EMG teleoperation (seed 004's data acquisition).

The subject holds a tracked wrist and an FSR ball and wears nine EMG electrodes, three per
band on the forearm, the upper arm and the shoulder. What the electrodes see comes from a
gravity-compensation / muscle-synergy model of the arm holding its pose:

1. **Arm posture**: shoulder at the origin (x forward, y left, z up, m), a two-link arm
   (upper arm ``L1``, forearm ``L2``, per subject) reaching the wrist position, the elbow
   swivelled down-and-out by an angle that follows the forearm roll; the wrist
   orientation (alpha, beta, gamma: yaw, pitch, roll of the hand, rad).
2. **Torques**: the gravity (and, weakly, inertial) load of upper arm, forearm, hand and
   the ball in hand about the shoulder (flexion, abduction) and the elbow (flexion), plus
   postural holding torques for humeral rotation, wrist flexion and forearm roll that grow
   with the distance from the relaxed posture, plus the grip force.
3. **Muscles**: each torque is split into an agonist / antagonist pair (positive and
   negative parts) on top of a per-muscle co-contraction level, with a 40 ms
   electromechanical lead (muscles fire before the limb moves).
4. **Electrodes**: each band's three electrodes, 120 degrees apart, pick up that band's
   muscles with a Gaussian angular sensitivity (crosstalk). A session draws a band
   rotation (electrode shift: the bands are put on by hand, no precise placement) and
   per-electrode gains; the signal is the rectified, filtered envelope with multiplicative
   correlated noise (coefficient of variation ``cv``) and an additive floor, at 100 Hz.

Trajectories follow the paper's two training modalities: **NTA** waypoints uniformly over
the reachable space with grasps at random times; **TA** waypoints mostly around the two
object locations (the ball's pedestal, the place spot on the table) with grasps at the
ball and releases at the place spot. Segments are minimum-jerk with peak wrist speed at
most 0.5 m/s (the paper's "about 0.5 m/s" cap). The grasp force comes from an FSR under
the ball (logarithmic voltage law, ADC noise, inverted back to newtons).

Everything is drawn from ``numpy.random.Generator`` seeded from ``(seed, subject,
session)``; the same arguments give the same arrays, bit for bit.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ...errors import ConfigError

__all__ = ["SubjectParams", "Session", "record_session", "record_task_test", "pick_and_place_script", "OBJECTS_HUMAN_M", "HOME_HUMAN_M",
           "EMG_RATE_HZ", "ELECTRODES"]

F = NDArray[np.float64]
EMG_RATE_HZ = 100.0
ELECTRODES = tuple(f"{band}{i}" for band in ("forearm", "upperarm", "shoulder") for i in (1, 2, 3))
#: wrist positions relative to the shoulder, m: the ball on its pedestal and the place spot on the table
OBJECTS_HUMAN_M = {"ball": np.array([0.40, -0.12, -0.14]), "place": np.array([0.42, 0.10, -0.22])}
HOME_HUMAN_M = np.array([0.28, -0.08, -0.30])
GRASP_EULER = np.array([0.0, 0.15, 0.0])  # hand over the ball, slightly pitched down
_G = 9.81
#: modality parameters (modelling choices, see docs/teleop.md): TA stops near an object with
#: this probability and moves slower; NTA waves around at up to the paper's ~0.5 m/s
TA_NEAR_P = 0.6
TA_PEAK_SPEED_M_S = 0.30
NTA_PEAK_SPEED_M_S = 0.45
_LEAD_S = 0.04
# muscles: (band, angle around the limb in degrees, depth attenuation)
_MUSCLES = {
    "ant_deltoid": (2, 0.0, 1.0), "mid_deltoid": (2, 90.0, 1.0), "post_deltoid": (2, 180.0, 1.0),
    "pectoralis": (2, 330.0, 0.6), "infraspinatus": (2, 220.0, 0.5), "trapezius": (2, 130.0, 0.7),
    "biceps": (1, 0.0, 1.0), "triceps": (1, 180.0, 1.0), "brachialis": (1, 60.0, 0.6),
    "brachioradialis": (0, 40.0, 0.9), "flexors": (0, 300.0, 1.0), "extensors": (0, 150.0, 1.0),
    "pronator": (0, 340.0, 0.5), "supinator": (0, 200.0, 0.5),
}
_NAMES = tuple(_MUSCLES)


@dataclass(frozen=True)
class SubjectParams:
    """Anthropometry and physiology of one simulated subject (drawn from ``(seed, subject)``)."""

    l_upper_m: float
    l_fore_m: float
    m_upper_kg: float
    m_fore_kg: float
    m_hand_kg: float
    torque_scale: F  # per muscle, N m of load at full activation
    cocontraction: F  # per muscle, baseline activation 0..1
    muscle_angle_deg: F  # per muscle, angular position jitter included
    cv: float  # multiplicative noise of the envelope

    @classmethod
    def draw(cls, seed: int, subject: int) -> SubjectParams:
        rng = np.random.default_rng([seed, subject, 4004])
        n = len(_NAMES)
        base = np.array([a for (_, a, _) in _MUSCLES.values()])
        return cls(l_upper_m=float(rng.normal(0.30, 0.015)), l_fore_m=float(rng.normal(0.27, 0.012)),
                   m_upper_kg=float(rng.normal(2.0, 0.2)), m_fore_kg=float(rng.normal(1.3, 0.12)),
                   m_hand_kg=float(rng.normal(0.45, 0.05)), torque_scale=rng.uniform(8.0, 14.0, n),
                   cocontraction=rng.uniform(0.04, 0.10, n), muscle_angle_deg=base + rng.normal(0.0, 10.0, n),
                   cv=float(rng.uniform(0.28, 0.36)))


@dataclass(frozen=True)
class Session:
    """One recording at 100 Hz: EMG (volts), wrist pose, grasp force.

    :ivar t_s: (n,) sample times, s.
    :ivar emg_v: (n, 9) electrode envelopes, V.
    :ivar pose: (n, 6) x, y, z (m, shoulder frame) and alpha, beta, gamma (rad).
    :ivar force_n: (n,) grasp force as the FSR ball measured it, N.
    :ivar true_force_n: (n,) the force actually exerted, N.
    :ivar modality: ``"NTA"``, ``"TA"``, ``"TA-test"`` or ``"script"``.
    """

    t_s: F
    emg_v: F
    pose: F
    force_n: F
    true_force_n: F
    modality: str

    @property
    def targets(self) -> F:
        """(n, 7) x, y, z, alpha, beta, gamma, force: the regression targets."""
        return np.column_stack([self.pose, self.force_n])


def _min_jerk(s: F) -> F:
    return np.asarray(10 * s**3 - 15 * s**4 + 6 * s**5)


def _reachable(p: F, params: SubjectParams) -> bool:
    r = float(np.linalg.norm(p))
    return 0.18 < r < 0.95 * (params.l_upper_m + params.l_fore_m)


def _waypoints(rng: np.random.Generator, modality: str, duration_s: float, params: SubjectParams) -> list[tuple]:
    """(position, euler, dwell_s, grasp_force_n or 0, release) for each stop of the wrist."""
    stops: list[tuple] = []
    t = 0.0
    holding = False
    force = 0.0
    while t < duration_s:
        near = modality == "TA" and rng.random() < TA_NEAR_P
        if near:
            which = "ball" if not holding else "place"
            p = OBJECTS_HUMAN_M[which] + rng.normal(0.0, 0.05, 3)
            e = GRASP_EULER + rng.normal(0.0, 0.25, 3)
        else:
            while True:
                p = rng.uniform([0.12, -0.38, -0.42], [0.56, 0.26, 0.28])
                if _reachable(p, params):
                    break
            e = rng.uniform([-0.7, -0.6, -0.9], [0.7, 0.6, 0.9])
        if modality == "TA":
            if near and not holding:  # at the ball: grasp it
                force, holding = rng.uniform(6.0, 18.0), True
            elif near:  # at the place spot with the ball: release
                force, holding = 0.0, False
        else:
            force = rng.uniform(4.0, 20.0) if rng.random() < 0.35 else 0.0
        release = modality == "TA" and near and not holding
        if modality == "TA":  # purposeful: slower, and it stays while grasping or placing
            dwell, speed = (rng.uniform(1.5, 3.0) if near else rng.uniform(0.8, 1.5)), TA_PEAK_SPEED_M_S
        else:  # waving around the reach space
            dwell, speed = rng.uniform(0.2, 0.8), NTA_PEAK_SPEED_M_S
        stops.append((p, e, dwell, force, release, speed))
        t += dwell + 1.5
    return stops


def _path(stops: list[tuple], t: F, start: F) -> tuple[F, F]:
    """Pose (n, 6) and force (n,) along min-jerk segments between the stops."""
    pose = np.empty((t.size, 6))
    force = np.zeros(t.size)
    cur = np.concatenate([start, np.zeros(3)])
    cur_f = 0.0
    k = 0
    clock = 0.0
    for p, e, dwell, grasp, _release, peak in stops:
        nxt = np.concatenate([p, e])
        dist = float(np.linalg.norm(nxt[:3] - cur[:3]))
        rot = float(np.max(np.abs(nxt[3:] - cur[3:])))
        move_s = max(0.8, 1.875 * dist / peak, 1.875 * rot / 1.2)  # min-jerk peak = 1.875 x mean speed
        for seg_s, a, b, fa, fb in ((move_s, cur, nxt, cur_f, cur_f), (dwell, nxt, nxt, cur_f, grasp)):
            end = clock + seg_s
            n_end = int(np.searchsorted(t, end, side="right"))
            if n_end > k:
                s = _min_jerk(np.clip((t[k:n_end] - clock) / seg_s, 0.0, 1.0))
                pose[k:n_end] = a + s[:, None] * (b - a)
                # the grip builds up (or lets go) over the first 0.4 s of a dwell
                r = np.clip((t[k:n_end] - clock) / 0.4, 0.0, 1.0)
                force[k:n_end] = fa + r * (fb - fa)
            k, clock = n_end, end
            if k >= t.size:
                return pose, np.maximum(force, 0.0)
        cur, cur_f = nxt, grasp
    pose[k:] = cur
    force[k:] = cur_f
    return pose, np.maximum(force, 0.0)


def _activations(pose: F, force: F, holding_ball: F, params: SubjectParams, t: F) -> F:
    """(n, muscles) activations from the gravity / posture / grip load of each sample."""
    p = pose[:, :3]
    alpha, beta, gamma = pose[:, 3], pose[:, 4], pose[:, 5]
    r = np.linalg.norm(p, axis=1)
    l1, l2 = params.l_upper_m, params.l_fore_m
    r = np.clip(r, abs(l1 - l2) + 1e-3, l1 + l2 - 1e-3)
    u = p / r[:, None]
    # elbow on the circle of points l1 from the shoulder and l2 from the wrist
    cos_a = (l1**2 + r**2 - l2**2) / (2 * l1 * r)
    a = np.arccos(np.clip(cos_a, -1, 1))
    down = np.array([0.0, 0.0, -1.0])
    v = down - (u @ down)[:, None] * u
    v /= np.maximum(np.linalg.norm(v, axis=1), 1e-9)[:, None]
    w = np.cross(u, v)
    swivel = 0.35 + 0.5 * gamma  # the elbow swings out as the forearm rolls
    perp = np.cos(swivel)[:, None] * v - np.sin(swivel)[:, None] * w
    elbow = l1 * (np.cos(a)[:, None] * u + np.sin(a)[:, None] * perp)
    # inertial load, weak because the motion is slow (a few % of g)
    dt = float(t[1] - t[0]) if t.size > 1 else 0.01
    acc = np.gradient(np.gradient(p, dt, axis=0), dt, axis=0)
    m_hand = params.m_hand_kg + 0.15 * holding_ball  # (n,): the ball adds its weight while held
    grav = np.array([0.0, 0.0, _G]) + acc  # gravity plus the d'Alembert term, per kg
    tau_s = (np.cross(0.5 * elbow, -params.m_upper_kg * grav) + np.cross(0.5 * (elbow + p), -params.m_fore_kg * grav)
             + np.cross(p, -m_hand[:, None] * grav))
    fore = p - elbow
    n_el = np.cross(elbow, fore)
    n_el /= np.maximum(np.linalg.norm(n_el, axis=1), 1e-9)[:, None]
    m_f = params.m_fore_kg + m_hand
    com_f = (params.m_fore_kg * 0.5 + m_hand)[:, None] * fore / m_f[:, None]
    tau_e = np.einsum("ij,ij->i", np.cross(com_f, -m_f[:, None] * grav), n_el)
    flex, abd = -tau_s[:, 1], tau_s[:, 0]  # mass in front pulls the arm down: flexors hold it
    rot_hold = 6.0 * (alpha - 0.2 * abd / 10.0)  # humeral rotation held against soft tissue
    wrist = 5.0 * beta + 1.2 * m_hand * _G * 0.08 * np.cos(gamma)  # wrist pitch + the hand's weight
    roll = 5.0 * gamma
    grip = force / 20.0
    pos_, neg = (lambda x: np.maximum(x, 0.0)), (lambda x: np.maximum(-x, 0.0))
    loads = {
        "ant_deltoid": pos_(flex), "post_deltoid": neg(flex), "mid_deltoid": neg(abd) + 0.3 * pos_(flex),
        "pectoralis": pos_(abd) + pos_(rot_hold) * 0.6, "infraspinatus": neg(rot_hold), "trapezius": 0.4 * pos_(flex) + 0.4 * neg(abd),
        "biceps": pos_(tau_e) * 0.6 + 0.5 * neg(roll), "triceps": neg(tau_e), "brachialis": pos_(tau_e) * 0.5,
        "brachioradialis": pos_(tau_e) * 0.3 + 2.0 * grip, "flexors": pos_(wrist) + 8.0 * grip,
        "extensors": neg(wrist) + 5.0 * grip, "pronator": pos_(roll), "supinator": neg(roll) * 0.7,
    }
    act = np.column_stack([loads[m] for m in _NAMES]) / params.torque_scale
    return np.asarray(params.cocontraction + np.clip(act, 0.0, 1.5))


def _mixing(params: SubjectParams, rng: np.random.Generator) -> F:
    """(9, muscles) electrode sensitivities, with this session's band rotations and gains."""
    rotation = rng.normal(0.0, 12.0, 3)  # electrode shift, degrees, per band
    gains = rng.lognormal(0.0, 0.15, 9)
    mix = np.zeros((9, len(_NAMES)))
    for m, name in enumerate(_NAMES):
        band, _, depth = _MUSCLES[name]
        for i in range(3):
            angle = 120.0 * i + rotation[band]
            d = (params.muscle_angle_deg[m] - angle + 180.0) % 360.0 - 180.0
            mix[3 * band + i, m] = depth * np.exp(-0.5 * (d / 45.0) ** 2)
    return np.asarray(gains[:, None] * mix)


def _envelope_noise(rng: np.random.Generator, n: int, tau_s: float = 0.03) -> F:
    """(n, 9) AR(1) unit-variance noise with time constant ``tau_s`` at 100 Hz."""
    phi = np.exp(-1.0 / (EMG_RATE_HZ * tau_s))
    e = rng.normal(0.0, np.sqrt(1 - phi**2), (n, 9))
    out = np.empty_like(e)
    acc = rng.normal(0.0, 1.0, 9)
    for k in range(n):
        acc = phi * acc + e[k]
        out[k] = acc
    return out


def _fsr_measure(force: F, rng: np.random.Generator) -> F:
    """FSR ball: V = 0.9 ln(1 + F / 0.8 N) plus 10 mV ADC noise, inverted to newtons."""
    v = 0.9 * np.log1p(force / 0.8) + rng.normal(0.0, 0.01, force.shape)
    return np.asarray(np.maximum(0.8 * np.expm1(v / 0.9), 0.0))


def _emg(pose: F, force: F, holding: F, t: F, params: SubjectParams, mix: F, rng: np.random.Generator) -> F:
    lead = int(round(_LEAD_S * EMG_RATE_HZ))
    idx = np.minimum(np.arange(t.size) + lead, t.size - 1)  # EMG leads the motion it causes
    act = _activations(pose[idx], force[idx], holding[idx], params, t)
    clean = act @ mix.T  # V at the electrode output (MyoBock-style 0..5 V envelope, gain ~2 V)
    clean *= 2.0
    noisy = clean * (1.0 + params.cv * _envelope_noise(rng, t.size)) + rng.normal(0.0, 0.02, clean.shape)
    return np.asarray(np.maximum(noisy, 0.0))  # a rectified envelope is never negative


def record_session(seed: int, subject: int, session: int, modality: str, duration_s: float = 240.0) -> Session:
    """One training session of ``modality`` (``"NTA"`` or ``"TA"``), 100 Hz, ``duration_s`` s.

    :raises ValueError: for an unknown modality.
    """
    if modality not in ("NTA", "TA"):
        raise ConfigError(f"modality must be 'NTA' or 'TA', got {modality!r}")
    params = SubjectParams.draw(seed, subject)
    rng = np.random.default_rng([seed, subject, session, 0 if modality == "NTA" else 1])
    mix = _mixing(params, np.random.default_rng([seed, subject, session, 77]))
    t = np.arange(int(round(duration_s * EMG_RATE_HZ))) / EMG_RATE_HZ
    stops = _waypoints(rng, modality, duration_s, params)
    pose, force = _path(stops, t, HOME_HUMAN_M)
    holding = (force > 1.0).astype(np.float64) if modality == "TA" else np.zeros(t.size)
    emg = _emg(pose, force, holding, t, params, mix, rng)
    return Session(t, emg, pose, _fsr_measure(force, rng), force, modality)


def record_task_test(seed: int, subject: int, session: int, duration_s: float = 120.0) -> Session:
    """A task-oriented test recording with the electrodes of training ``session``.

    The wrist trajectory and the FSR reading depend on ``(seed, subject)`` only, so every
    model of a subject (NTA or TA) is scored on the same task-relevant motion (TA-style
    waypoints around the ball and the place spot, grasp at the ball, release at the spot)
    and the same test-target variance; only the electrodes (``session``'s band shift and
    gains, the bands are not put on again) and the EMG noise belong to the session.
    """
    params = SubjectParams.draw(seed, subject)
    shared = np.random.default_rng([seed, subject, 5005])
    mix = _mixing(params, np.random.default_rng([seed, subject, session, 77]))
    t = np.arange(int(round(duration_s * EMG_RATE_HZ))) / EMG_RATE_HZ
    stops = _waypoints(shared, "TA", duration_s, params)
    pose, force = _path(stops, t, HOME_HUMAN_M)
    holding = (force > 1.0).astype(np.float64)
    measured = _fsr_measure(force, shared)
    emg = _emg(pose, force, holding, t, params, mix, np.random.default_rng([seed, subject, session, 3]))
    return Session(t, emg, pose, measured, force, "TA-test")


def pick_and_place_script(seed: int, subject: int, session: int, grasp_force_n: float = 12.0) -> Session:
    """The demo's task in the subject's own session (same electrodes as training ``session``):
    rest, reach the ball, grasp, carry it to the place spot, release, return home."""
    params = SubjectParams.draw(seed, subject)
    rng = np.random.default_rng([seed, subject, session, 2])
    mix = _mixing(params, np.random.default_rng([seed, subject, session, 77]))
    above_ball = OBJECTS_HUMAN_M["ball"] + np.array([0.0, 0.0, 0.10])
    above_place = OBJECTS_HUMAN_M["place"] + np.array([0.0, 0.0, 0.10])
    e = GRASP_EULER + np.array([0.25, 0.0, -0.3])  # the hand turns to come over the ball
    e2 = GRASP_EULER + np.array([-0.2, 0.0, 0.3])  # and the other way to set it down
    v = TA_PEAK_SPEED_M_S
    stops = [(HOME_HUMAN_M, np.zeros(3), 1.5, 0.0, False, v), (above_ball, e, 0.5, 0.0, False, v),
             (OBJECTS_HUMAN_M["ball"], e, 2.0, grasp_force_n, False, v), (above_ball, e, 0.3, grasp_force_n, False, v),
             (above_place, e2, 0.3, grasp_force_n, False, v), (OBJECTS_HUMAN_M["place"], e2, 2.0, 0.0, True, v),
             (above_place, e2, 0.5, 0.0, False, v), (HOME_HUMAN_M, np.zeros(3), 2.0, 0.0, False, v)]
    duration = sum(s[2] for s in stops) + 1.5 * len(stops) + 4.0
    t = np.arange(int(round(duration * EMG_RATE_HZ))) / EMG_RATE_HZ
    pose, force = _path(stops, t, HOME_HUMAN_M)
    holding = (force > 1.0).astype(np.float64)
    emg = _emg(pose, force, holding, t, params, mix, rng)
    return Session(t, emg, pose, _fsr_measure(force, rng), force, "script")
