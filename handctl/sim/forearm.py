"""A forearm that presses on FSR sensor bands: muscle-contraction-induced (MCI) force.

The model follows the physiology the SEM Glove paper builds on (section 2.1):

* **Isotonic** finger flexion (closing) shortens the finger flexors, whose bellies bunch
  up toward the elbow: force rises on the elbow band (SBe) over the flexor compartment and
  falls on the wrist band (SBw), where tendons thin out. Extension (opening) reverses it.
  Sensors over the extensor compartment of SBe see the opposite, weaker effect.
* **Isometric** grip (grasp) hardens every forearm muscle: force rises on both bands, in
  proportion to the grip effort, which grows with the object's weight.
* Loosening the grip before opening lowers both bands (the paper labels it rest).

So the force on sensor ``i`` is, in N::

    F_i(t) = preload_i + a_i * flexion(t) + c_i * grip(t) + fluctuation_i(t)

``flexion`` is 0 (open) .. 1 (fist), ``grip`` the isometric effort as a fraction of maximum
voluntary contraction; ``a_i`` and ``c_i`` depend on where sensor ``i`` sits around the
forearm (band placement A / B / C rotates the band), on the strap tightness and on the
subject. ``fluctuation`` is physiological: slow postural sway, the radial pulse under the
wrist band, grip-force wobble while holding, and small fidgets during holds. Everything is
a deterministic function of time, so it is vectorised and independent of read order;
the FSR fake adds per-sample sensor noise and converts to volts.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import ConfigError

__all__ = ["LABELS", "GraspObject", "OBJECTS", "PLACEMENTS", "ForearmSubject", "TaskScript", "Forearm", "forearm_of",
           "attach", "fingertip_force_n", "FINGER_SHARE"]

FloatArray = NDArray[np.float64]
#: ground-truth labels, index = label code
LABELS = ("rest", "open", "close", "grasp")
REST, OPEN, CLOSE, GRASP = range(4)
_G = 9.81


@dataclass(frozen=True)
class GraspObject:
    """Something to grasp. :ivar closure: flexion 0..1 at which the fingers meet it.
    :ivar mass_kg: its mass (or the payload hung on it), kg."""

    name: str
    closure: float
    mass_kg: float


#: the paper's three objects (their masses are not published: plausible household items)
#: and the dumbbell bar with its three payloads
OBJECTS = {
    "A": GraspObject("A", 0.55, 0.35),
    "B": GraspObject("B", 0.45, 0.60),
    "C": GraspObject("C", 0.65, 0.90),
    "1.2kg": GraspObject("1.2kg", 0.70, 1.2),
    "2.3kg": GraspObject("2.3kg", 0.70, 2.3),
    "3.4kg": GraspObject("3.4kg", 0.70, 3.4),
}
#: band rotation about the forearm axis, rad, for the paper's placements (Figure 13):
#: A puts FSR1 over brachioradialis, B turns the bands toward flexor carpi ulnaris, C
#: toward palmaris longus
PLACEMENTS = {"A": 0.0, "B": 0.6, "C": -0.5}


@dataclass(frozen=True)
class ForearmSubject:
    """One person's physiology (draw seeded ones with :meth:`draw`).

    :ivar speed: motion speed factor (> 1 faster); isotonic moves last ``0.6 s / speed``.
    :ivar flex_gain_n: elbow-band force gain of full flexion over the flexors, N.
    :ivar wrist_gain_n: wrist-band force drop of full flexion, N.
    :ivar grip_gain_n: force per unit grip effort (fraction of MVC), N.
    :ivar preload_n: strap preload on a sensor at nominal tightness, N.
    :ivar tightness: how tight this person straps the bands (1 nominal).
    :ivar sway_n: postural force fluctuation at rest, N (RMS).
    :ivar pulse_n: radial pulse amplitude under the wrist band, N.
    :ivar heart_rate_hz: pulse rate, Hz.
    :ivar grip_base: grip effort for a weightless object, fraction of MVC.
    :ivar grip_max_n: maximum grip force, N. :ivar safety: grip safety margin over slip.
    :ivar reaction_s: delay between a cue and the movement, s.
    :ivar fidget_per_s: rate of small involuntary posture changes during holds, 1/s.
    """

    name: str = "s0"
    speed: float = 1.0
    flex_gain_n: float = 1.2
    wrist_gain_n: float = 0.5
    grip_gain_n: float = 8.0
    preload_n: float = 1.2
    tightness: float = 1.0
    sway_n: float = 0.012
    pulse_n: float = 0.02
    heart_rate_hz: float = 1.15
    grip_base: float = 0.07
    grip_max_n: float = 380.0
    safety: float = 1.6
    reaction_s: float = 0.3
    fidget_per_s: float = 0.08

    @classmethod
    def draw(cls, rng: np.random.Generator, name: str = "s") -> ForearmSubject:
        """A plausible random adult (ranges from FMG and grip-force literature)."""
        u = rng.uniform
        return cls(name=name, speed=float(u(0.7, 1.3)), flex_gain_n=float(u(0.8, 1.6)), wrist_gain_n=float(u(0.3, 0.7)),
                   grip_gain_n=float(u(5.0, 11.0)), preload_n=float(u(0.9, 1.6)), tightness=float(u(0.8, 1.2)),
                   sway_n=float(u(0.006, 0.02)), pulse_n=float(u(0.01, 0.04)), heart_rate_hz=float(u(0.95, 1.4)),
                   grip_base=float(u(0.05, 0.10)), grip_max_n=float(u(300.0, 460.0)), safety=float(u(1.3, 2.0)),
                   reaction_s=float(u(0.2, 0.45)), fidget_per_s=float(u(0.03, 0.15)))

    def grip_effort(self, mass_kg: float) -> float:
        """Isometric grip effort (fraction of MVC) to hold ``mass_kg`` with two-sided friction 0.7."""
        return self.grip_base + mass_kg * _G * self.safety / (2 * 0.7) / self.grip_max_n


@dataclass
class TaskScript:
    """What the subject does, as segments between which flexion and grip move by minimum jerk.

    Build it with :meth:`hold`, :meth:`move`, :meth:`grasp` ... in time order; after the
    last segment everything holds still (label rest).

    :ivar tone: physiological-fluctuation scale per segment (1 hand resting on the
        table, higher with the arm lifted).
    """

    start_s: float = 0.0
    starts: list[float] = field(default_factory=list)
    ends: list[float] = field(default_factory=list)
    f0: list[float] = field(default_factory=list)
    f1: list[float] = field(default_factory=list)
    g0: list[float] = field(default_factory=list)
    g1: list[float] = field(default_factory=list)
    label: list[int] = field(default_factory=list)
    tone: list[float] = field(default_factory=list)
    mass_kg: list[float] = field(default_factory=list)
    marks: list[tuple[str, float, float]] = field(default_factory=list)

    @property
    def end_s(self) -> float:
        return self.ends[-1] if self.ends else self.start_s

    @property
    def flexion_now(self) -> float:
        return self.f1[-1] if self.f1 else 0.0

    @property
    def grip_now(self) -> float:
        return self.g1[-1] if self.g1 else 0.0

    def _add(self, duration_s: float, label: int, f1: float, g1: float, tone: float, mass_kg: float | None = None) -> None:
        if not duration_s > 0:
            raise ConfigError(f"segment duration must be positive, got {duration_s!r}")
        t0 = self.end_s
        self.starts.append(t0)
        self.ends.append(t0 + duration_s)
        self.f0.append(self.flexion_now)
        self.g0.append(self.grip_now)
        self.f1.append(f1)
        self.g1.append(g1)
        self.label.append(label)
        self.tone.append(tone)
        self.mass_kg.append(self.mass_kg[-1] if mass_kg is None and self.mass_kg else (mass_kg or 0.0))

    def hold(self, duration_s: float, tone: float = 1.4) -> TaskScript:
        """Keep the posture (label rest)."""
        self._add(duration_s, REST, self.flexion_now, self.grip_now, tone)
        return self

    def move(self, flexion: float, duration_s: float, tone: float = 1.4) -> TaskScript:
        """Isotonic move to ``flexion``; labelled close when flexing, open when extending."""
        label = CLOSE if flexion > self.flexion_now else OPEN
        self._add(duration_s, label, flexion, self.grip_now, tone)
        return self

    def grasp(self, obj: GraspObject, effort: float, duration_s: float, tone: float = 1.4) -> TaskScript:
        """Isometric rise of grip to ``effort`` on ``obj`` (flexion stays at contact)."""
        self._add(duration_s, GRASP, self.flexion_now, effort, tone, mass_kg=obj.mass_kg)
        return self

    def loosen(self, duration_s: float, tone: float = 1.4) -> TaskScript:
        """Grip back to zero before opening (the paper treats this as rest)."""
        self._add(duration_s, REST, self.flexion_now, 0.0, tone, mass_kg=0.0)
        return self

    def mark(self, name: str, t0: float, t1: float) -> None:
        """Remember a named interval (e.g. a cue), s."""
        self.marks.append((name, t0, t1))

    # -- protocol builders --------------------------------------------------------------
    def cue(self, posture: str, duration_s: float, subject: ForearmSubject, tone: float = 1.0) -> TaskScript:
        """Follow a cue ``"open"``, ``"close"`` or ``"rest"`` (relaxed hand, flexion 0.35) lasting ``duration_s``."""
        target = {"open": 0.0, "close": 1.0, "rest": 0.35}[posture]
        t0 = self.end_s
        move_s = 0.6 / subject.speed
        if abs(target - self.flexion_now) > 1e-9 and duration_s > subject.reaction_s + move_s:
            self.hold(subject.reaction_s, tone).move(target, move_s, tone)
        self.hold(t0 + duration_s - self.end_s, tone)
        self.mark(posture, t0, self.end_s)
        return self

    def open_close_trials(self, n: int, subject: ForearmSubject, rng: np.random.Generator) -> TaskScript:
        """``n`` close-then-open cycles from an open hand, with random holds."""
        for _ in range(n):
            self.hold(rng.uniform(1.5, 3.0))
            self.move(1.0, self._move_s(subject, rng))
            self.hold(rng.uniform(1.5, 3.0))
            self.move(0.0, self._move_s(subject, rng))
        return self.hold(rng.uniform(1.5, 3.0))

    def grasp_trials(self, obj: GraspObject, n: int, subject: ForearmSubject, rng: np.random.Generator,
                     hold_s: tuple[float, float] = (2.0, 3.5)) -> TaskScript:
        """``n`` grasps of ``obj``: close to contact, isometric rise, hold, loosen, open."""
        effort = subject.grip_effort(obj.mass_kg)
        for _ in range(n):
            self.hold(rng.uniform(1.5, 3.0))
            self.move(obj.closure, self._move_s(subject, rng) * obj.closure)
            self.grasp(obj, effort * rng.uniform(0.9, 1.1), rng.uniform(0.35, 0.7) / subject.speed)
            self.hold(rng.uniform(*hold_s))
            self.loosen(rng.uniform(0.25, 0.45))
            self.move(0.0, self._move_s(subject, rng) * obj.closure)
        return self.hold(rng.uniform(1.5, 3.0))

    @staticmethod
    def _move_s(subject: ForearmSubject, rng: np.random.Generator) -> float:
        return float(rng.uniform(0.5, 0.8) / subject.speed)

    # -- evaluation ------------------------------------------------------------------------
    def _arrays(self) -> dict[str, NDArray[Any]]:
        return {k: np.asarray(getattr(self, k), dtype=np.float64)
                for k in ("starts", "ends", "f0", "f1", "g0", "g1", "label", "tone", "mass_kg")}

    def evaluate(self, t: ArrayLike) -> dict[str, NDArray[Any]]:
        """Flexion, grip, label, tone and mass at times ``t`` (s), vectorised."""
        times = np.atleast_1d(np.asarray(t, dtype=np.float64))
        if not self.starts:
            z = np.zeros_like(times)
            return {"flexion": z, "grip": z.copy(), "label": z.astype(np.int64), "tone": z + 1.0, "mass_kg": z.copy(),
                    "moving": z.astype(bool)}
        a = self._arrays()
        i = np.clip(np.searchsorted(a["starts"], times, side="right") - 1, 0, len(self.starts) - 1)
        dur = a["ends"][i] - a["starts"][i]
        tau = np.clip((times - a["starts"][i]) / dur, 0.0, 1.0)
        s = tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)
        after = times >= a["ends"][-1]
        before = times < a["starts"][0]
        label = np.where(after | before, REST, a["label"][i]).astype(np.int64)
        return {"flexion": a["f0"][i] + (a["f1"][i] - a["f0"][i]) * s, "grip": a["g0"][i] + (a["g1"][i] - a["g0"][i]) * s,
                "label": label, "tone": a["tone"][i], "mass_kg": a["mass_kg"][i],
                "moving": (label != REST) & (a["f0"][i] != a["f1"][i])}


class Forearm:
    """A subject wearing SBe (``n_elbow`` sensors) and SBw (``n_wrist``) and following ``script``.

    :param rng: the donning's random stream (sensor seating, rotation jitter).
    :param placement: ``"A"``, ``"B"`` or ``"C"`` (:data:`PLACEMENTS`).
    :param tightness: strap tightness factor (``None``: the subject's habit).
    """

    def __init__(self, subject: ForearmSubject, script: TaskScript, rng: np.random.Generator, *, placement: str = "A",
                 tightness: float | None = None, n_elbow: int = 8, n_wrist: int = 4) -> None:
        if placement not in PLACEMENTS:
            raise ConfigError(f"placement must be one of {sorted(PLACEMENTS)}, got {placement!r}")
        self.subject, self.script, self.placement = subject, script, placement
        self.n_elbow, self.n_wrist = int(n_elbow), int(n_wrist)
        self.tightness = subject.tightness if tightness is None else float(tightness)
        n = self.n_elbow + self.n_wrist
        self.band_of_channel = np.array([0] * self.n_elbow + [1] * self.n_wrist)
        rot = PLACEMENTS[placement] + rng.normal(0.0, 0.12)
        theta = np.concatenate([2 * np.pi * np.arange(self.n_elbow) / self.n_elbow,
                                2 * np.pi * np.arange(self.n_wrist) / self.n_wrist + np.pi / self.n_wrist]) + rot
        flexor = np.maximum(np.cos(theta), 0.0) ** 1.5  # ventral compartment at theta = 0
        extensor = np.maximum(np.cos(theta - np.pi), 0.0) ** 1.5
        radial = np.maximum(np.cos(theta - np.pi / 2), 0.0) ** 2  # radial artery / brachioradialis side
        seat = np.exp(rng.normal(0.0, 0.25, n))  # how well each sensor sits on the skin
        transmit = math.sqrt(self.tightness)  # a tighter strap couples more of the bulge
        elbow = self.band_of_channel == 0
        s = subject
        self.preload_n = s.preload_n * self.tightness * rng.uniform(0.7, 1.3, n)
        self.flex_n = np.where(elbow, s.flex_gain_n * (flexor - 0.35 * extensor + 0.1),
                               -s.wrist_gain_n * (flexor + 0.3)) * seat * transmit
        self.grip_n = np.where(elbow, 1.0, 0.7) * s.grip_gain_n * (0.25 + flexor + 0.5 * extensor) * seat * transmit
        self.pulse_n = np.where(elbow, 0.1, 1.0) * s.pulse_n * (0.2 + radial) * seat
        # Postural sway: a few slow sinusoids mixed into every sensor (correlated, as real sway is).
        k = 6
        self._sway_hz = rng.uniform(0.1, 1.0, k)
        self._sway_phase = rng.uniform(0.0, 2 * np.pi, k)
        mix = rng.normal(0.0, 1.0, (k, n))
        # Each sensor's sway has RMS sway_n (times its seating): sum of k unit sinusoids has RMS |mix| / sqrt(2).
        self._sway_mix = mix / np.linalg.norm(mix, axis=0) * math.sqrt(2.0) * s.sway_n * seat
        # Grip-force wobble while holding: one shared signal, 0.5-3 Hz, ~2 % of the effort (force steadiness at 10-20 % MVC).
        self._wobble_hz = rng.uniform(0.5, 3.0, k)
        self._wobble_phase = rng.uniform(0.0, 2 * np.pi, k)
        self._wobble_amp = 0.02 * math.sqrt(2.0 / k) * rng.uniform(0.5, 1.5, k)
        self._pulse_phase = float(rng.uniform(0.0, 2 * np.pi))
        self._fidget_seed = int(rng.integers(2**63))
        self._fidgets: FloatArray = np.zeros((0, 3))
        self._fidgets_end = math.nan

    @property
    def n_channels(self) -> int:
        return self.n_elbow + self.n_wrist

    @property
    def channels(self) -> tuple[str, ...]:
        return tuple(f"SBe{i}" for i in range(self.n_elbow)) + tuple(f"SBw{i}" for i in range(self.n_wrist))

    def _fidget_table(self) -> FloatArray:
        """(n, 3) onset, duration, flexion amplitude of the fidgets during holds.

        Drawn from the script's length, so finish building the script before reading.
        """
        end = self.script.end_s
        if self._fidgets_end != end:
            rng = np.random.default_rng(self._fidget_seed)
            count = rng.poisson(self.subject.fidget_per_s * max(end - self.script.start_s, 0.0))
            onset = np.sort(rng.uniform(self.script.start_s, max(end, self.script.start_s + 1e-9), count))
            self._fidgets = np.column_stack([onset, rng.uniform(0.3, 0.8, count), rng.normal(0.0, 0.025, count)])
            self._fidgets_end = end
        return self._fidgets

    def kinematics(self, t: ArrayLike) -> dict[str, NDArray[Any]]:
        """The script at ``t`` plus fidgets: flexion, grip, label, tone, mass_kg."""
        times = np.atleast_1d(np.asarray(t, dtype=np.float64))
        k = self.script.evaluate(times)
        flexion = k["flexion"].copy()
        table = self._fidget_table()
        if table.shape[0]:
            near = (table[:, 0] < times[-1] + 1.0) & (table[:, 0] + table[:, 1] > times[0] - 1.0)
            for onset, dur, amp in table[near]:
                tau = np.clip((times - onset) / dur, 0.0, 1.0)
                flexion += amp * 0.5 * (1.0 - np.cos(2 * np.pi * tau)) * np.logical_not(k["moving"])
        k["flexion"] = np.clip(flexion, 0.0, 1.0)
        return k

    def force_n(self, t: ArrayLike) -> FloatArray:
        """(len(t), n_channels) MCI force on every sensor, N (without per-sample sensor noise)."""
        times = np.atleast_1d(np.asarray(t, dtype=np.float64))
        k = self.kinematics(times)
        wobble = np.sin(2 * np.pi * times[:, None] * self._wobble_hz + self._wobble_phase) @ self._wobble_amp
        grip = k["grip"] * (1.0 + wobble)
        sway = (np.sin(2 * np.pi * times[:, None] * self._sway_hz + self._sway_phase) @ self._sway_mix) * k["tone"][:, None]
        beat = 2 * np.pi * self.subject.heart_rate_hz * times + self._pulse_phase
        pulse = np.maximum(np.sin(beat), 0.0) ** 3 + 0.3 * np.sin(2 * beat)  # sharp systolic upstroke
        force = (self.preload_n + k["flexion"][:, None] * self.flex_n + grip[:, None] * self.grip_n
                 + sway + pulse[:, None] * self.pulse_n)
        return np.maximum(force, 0.0)

    def labels(self, t: ArrayLike) -> NDArray[np.int64]:
        """Ground-truth label code (index into :data:`LABELS`) at ``t``."""
        return np.asarray(self.script.evaluate(t)["label"], dtype=np.int64)

    def grasped(self, t: float) -> tuple[bool, float]:
        """(object held, its mass kg) at ``t``: for a glove fake sharing the world."""
        k = self.script.evaluate([t])
        return bool(k["grip"][0] > 1e-6), float(k["mass_kg"][0])


def forearm_of(world: object) -> Forearm | None:
    """The forearm attached to a SimWorld (``world.extensions["forearm"]``), if any."""
    ext = getattr(world, "extensions", {})
    fa = ext.get("forearm")
    return fa if isinstance(fa, Forearm) else None


#: how a held object's squeeze splits over thumb, index and middle fingertips (the thumb
#: opposes the two fingers)
FINGER_SHARE = np.array([0.45, 0.30, 0.25])


def fingertip_force_n(held: bool, mass_kg: float, level: float, assist_n: float = 20.0) -> FloatArray:
    """(3,) thumb / index / middle fingertip force on a held object, N.

    The person squeezes enough for two-sided friction 0.7 with a 1.5 safety margin; a glove
    at assistance ``level`` (0..1) adds ``assist_n * level`` in total. Nothing held: zero.
    """
    if not held:
        return np.zeros(3)
    human_n = mass_kg * _G * 1.5 / (2 * 0.7)
    return FINGER_SHARE * (human_n + assist_n * level)


def attach(world: object, forearm: Forearm) -> Forearm:
    """Put ``forearm`` on ``world`` for every fake that reads it.

    ``sim://fsr`` and ``sim://hand/glove`` read ``extensions["forearm"]``; the serial-bridge
    emulators behind ``sim://fsrband`` / ``fsrband+serial`` and ``sim://semglove`` read the
    ``fsr_force_source`` (``t -> (n,) N``) and ``semglove_force_source``
    (``(t, level) -> (3,) N``) hooks, set here from the same forearm.
    """
    ext = world.extensions  # type: ignore[attr-defined]
    ext["forearm"] = forearm
    ext["fsr_force_source"] = lambda t: forearm.force_n([t])[0]
    ext["semglove_force_source"] = lambda t, level: fingertip_force_n(*forearm.grasped(t), level)
    return forearm
