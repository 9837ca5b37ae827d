"""Emulation profiles for the Robo-Limb firmware: how kind the emulated hand is.

``ideal`` is the emulator as it was before profiles existed (Table 3.2 travel, 20 ms
feedback, 3 % unit variation, 2 % per-motion speed jitter). ``thesis`` adds the error
sources the thesis names but did not measure; the magnitudes below are assumptions, each
tied to the passage that names the effect (section numbers of seed 001):

* **battery** (section 5.2: the listener "depends on the battery condition", all runs used
  a fully charged battery): speed falls linearly with simulated time, 8 % per hour. A
  fully charged Li-ion pack sags from ~4.2 V to ~3.9 V over its first part of discharge,
  ~7 %, and a DC motor's free speed is proportional to its voltage.
* **motion-to-motion speed variation** (section 5.2: "we assume that the velocity ... is
  constant"; section 3.4.3 calibrates once): 5 % s.d. per motion instead of 2 %.
* **load** (section 5.2, same passage: speed depends on what the motors drive): every
  other digit already moving when a digit starts takes 1.5 % off its speed (the digits
  share one battery and its internal resistance).
* **inertia**: after a stop command the drive current is cut at once but the digit coasts
  for 20 ms (one feedback period) at full speed, unseen in the current. Assumption.
* **feedback lag and dropped frames** (section 3.2: feedback reaches the listener through
  ROS topics): every frame arrives 0..8 ms late (uniform) and 1 % are lost.
* **the thumb's sporadic failure** (section 4, discussion of Table 4.1: "repeated
  oscillations in the current levels, even when the finger was standing still"): current
  bursts of 0.1..0.4 s on the resting thumb at 0.5 per second.
* **soft objects** (section 5.2: "it can still move slightly, since the material does not
  fully stop its motion"): an obstacle yields 0.05..0.2 closure at 30 % speed while the
  current reads as blocked (``ideal``: 0..0.1). The firmware judges a stall from the
  current (section 2.3.1: "Touch Bionics uses the current load for stopping the motion of
  the fingers when hitting an obstacle"), so its status byte says stalled closed one
  feedback period (20 ms) after contact whether or not the object still gives: the status
  byte does not reveal the yield (``ideal``: the status follows the kinematics, as before).
* **ground truth error** (section 4, Polhemus Liberty on the thumb and index proximal
  phalanx): the scored "true" angle carries a per-session sensor-mounting offset of
  1 degree s.d. per digit and 1 degree s.d. of noise per reading.
* **trials**: the Table 3.1 pre-shapes, chosen at random (section 4: "a sequence of 450
  preshapes, randomly chosen from the nine pre-shapes, listed in table 3.1"), not random
  per-digit moves (``ideal`` keeps the random moves, so its figures are unchanged).
"""

from __future__ import annotations

from dataclasses import dataclass

from ...errors import ConfigError

__all__ = ["EmulationProfile", "PROFILES", "profile"]


@dataclass(frozen=True)
class EmulationProfile:
    """Magnitudes of the emulated hand's error sources (see the module docstring).

    :ivar unit_variation: relative s.d. of this unit's travel times around Table 3.2.
    :ivar speed_jitter: relative s.d. of each new motion's speed.
    :ivar battery_droop_per_h: relative speed lost per hour of simulated time (capped at 30 %).
    :ivar load_slowdown: relative speed lost per other digit moving when a motion starts.
    :ivar coast_s: time a digit keeps moving after a stop command, current already cut, s.
    :ivar feedback_lag_s: each frame is delayed uniformly in 0..this, s.
    :ivar drop_rate: probability that a feedback frame is lost.
    :ivar spurious_digits: digits with current bursts at rest.
    :ivar spurious_rate_hz: rate of those bursts, 1/s.
    :ivar soft_give: (min, max) closure an obstacle yields after contact.
    :ivar soft_give_rate: speed while pressing into it, fraction of free speed.
    :ivar truth_offset_deg: s.d. of the per-digit offset of the ground-truth angle, degrees.
    :ivar truth_noise_deg: s.d. of the per-reading noise of the ground-truth angle, degrees.
    :ivar preshape_trials: trials are Table 3.1 pre-shapes (else random per-digit moves).
    :ivar contact_stall_s: the status byte reports a stall this long after contact, s
        (``None``: only when the digit truly stops).
    """

    name: str
    unit_variation: float = 0.03
    speed_jitter: float = 0.02
    battery_droop_per_h: float = 0.0
    load_slowdown: float = 0.0
    coast_s: float = 0.0
    feedback_lag_s: float = 0.0
    drop_rate: float = 0.0
    spurious_digits: tuple[str, ...] = ()
    spurious_rate_hz: float = 0.0
    soft_give: tuple[float, float] = (0.0, 0.1)
    soft_give_rate: float = 0.3
    truth_offset_deg: float = 0.0
    truth_noise_deg: float = 0.0
    preshape_trials: bool = False
    contact_stall_s: float | None = None


PROFILES: dict[str, EmulationProfile] = {
    "ideal": EmulationProfile("ideal"),
    "thesis": EmulationProfile(
        "thesis", unit_variation=0.03, speed_jitter=0.05, battery_droop_per_h=0.08, load_slowdown=0.015,
        coast_s=0.02, feedback_lag_s=0.008, drop_rate=0.01, spurious_digits=("thumb",), spurious_rate_hz=0.5,
        soft_give=(0.05, 0.2), soft_give_rate=0.3, truth_offset_deg=1.0, truth_noise_deg=1.0, preshape_trials=True,
        contact_stall_s=0.02),
}


def profile(name: str) -> EmulationProfile:
    """The profile called ``name`` (``"ideal"`` or ``"thesis"``).

    :raises ConfigError: for an unknown name.
    """
    try:
        return PROFILES[name]
    except KeyError as exc:
        raise ConfigError(f"unknown emulation profile {name!r}; choose one of {sorted(PROFILES)}") from exc
