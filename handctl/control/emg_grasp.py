"""Close the hand while an EMG envelope is above threshold; open it when it falls.

The simplest myoelectric grasp controller: linear envelope -> hysteresis trigger ->
``close_all`` / ``open_all``. Thresholds are calibrated from a period of rest as
multiples of the resting envelope, so the same settings work across electrode gains.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import ConfigError, DeviceError, DeviceStateError
from ..interfaces import EMGChannel, Hand
from ..triggers import EnvelopeDetector, HysteresisTrigger

__all__ = ["EMGGraspController", "ControllerEvent"]


@dataclass(frozen=True)
class ControllerEvent:
    """A command the controller sent.

    :ivar timestamp: s, when the command was sent (clock of the hand).
    :ivar command: ``"close"`` or ``"open"``.
    :ivar crossing_s: s, time of the envelope sample that crossed the threshold.
    :ivar envelope_v: envelope at the crossing, V.
    """

    timestamp: float
    command: str
    crossing_s: float
    envelope_v: float


class EMGGraspController:
    """On/off myoelectric grasp control of any velocity-mode :class:`~handctl.interfaces.Hand`.

    :param hand: an open hand with the ``digit_velocity`` command mode.
    :param emg: an open EMG channel; channel ``channel`` drives the trigger.
    :param on_factor: close threshold as a multiple of the resting envelope.
    :param off_factor: open threshold as a multiple of the resting envelope (< on_factor).
    :param cutoff_hz: envelope low-pass cut-off, Hz.
    :param min_hold_s: refractory time between commands, s.
    :param velocity: digit velocity in the hand's units (``None``: its maximum).
    """

    #: the envelope and trigger classes (a subclass may swap in other implementations)
    detector_type: type[EnvelopeDetector] = EnvelopeDetector
    trigger_type: type[HysteresisTrigger] = HysteresisTrigger

    def __init__(self, hand: Hand, emg: EMGChannel, *, channel: int = 0, on_factor: float = 8.0,
                 off_factor: float = 4.0, cutoff_hz: float = 4.0, min_hold_s: float = 0.2,
                 velocity: float | None = None) -> None:
        if not 1.0 < off_factor < on_factor:
            raise ConfigError(f"need 1 < off_factor < on_factor, got off={off_factor}, on={on_factor}")
        self.hand, self.emg, self.channel = hand, emg, channel
        self.on_factor, self.off_factor, self.cutoff_hz = on_factor, off_factor, cutoff_hz
        self.min_hold_s, self.velocity = min_hold_s, velocity
        self.events: list[ControllerEvent] = []
        self.rest_envelope_v_: float | None = None
        self._detector = self.detector_type(emg.info.sample_rate_hz or 1000.0, cutoff_hz)
        self._trigger: HysteresisTrigger | None = None
        self._processed_s = 0.0

    def calibrate(self, rest_s: float = 0.8) -> float:
        """Measure the resting envelope over ``rest_s`` seconds of relaxed muscle; returns it, V."""
        values = []
        collected = 0.0
        while collected < rest_s:
            chunk = self.emg.read(timeout=1.0)
            env = self._detector.process(chunk)[:, self.channel]
            values.append(env)
            collected += chunk.duration_s
        # Skip the filter's start-up transient (first quarter) when averaging.
        env_all = np.concatenate(values)
        rest = float(np.mean(env_all[len(env_all) // 4:]))
        if not rest > 0:
            raise DeviceError("resting EMG envelope is zero: is the electrode connected?")
        self.rest_envelope_v_ = rest
        self._trigger = self.trigger_type(self.on_factor * rest, self.off_factor * rest, self.min_hold_s)
        return rest

    def step(self) -> list[ControllerEvent]:
        """Read one EMG chunk, update the trigger, command the hand; returns new events.

        An event's ``timestamp`` is the time of the chunk's last sample: the earliest moment
        the command could have been sent.
        """
        if self._trigger is None:
            raise DeviceStateError("call calibrate() before step() or run()")
        chunk = self.emg.read(timeout=1.0)
        self._processed_s += chunk.duration_s
        env = self._detector.process(chunk)[:, self.channel]
        sent_at = chunk.timestamp + (chunk.n_samples - 1) / chunk.sample_rate_hz
        new = []
        for crossing in self._trigger.update(env, chunk.sample_times()):
            if crossing.rising:
                self.hand.close_all(self.velocity)
            else:
                self.hand.open_all(self.velocity)
            new.append(ControllerEvent(sent_at, "close" if crossing.rising else "open", crossing.timestamp, crossing.level_v))
        if not new:
            self.hand.heartbeat()
        self.events.extend(new)
        return new

    def run(self, duration_s: float) -> list[ControllerEvent]:
        """Step until ``duration_s`` more seconds of EMG have been processed; returns the events."""
        start, until = len(self.events), self._processed_s + duration_s
        while self._processed_s < until - 1e-9:
            self.step()
        return self.events[start:]
