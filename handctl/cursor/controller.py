"""The cursor on any :class:`~handctl.interfaces.EMGChannel`: read, guard, chain, select.

:class:`CursorController` is what a user's script runs: it reads the channel, keeps a
lifted or saturated electrode out of the chain (the selector is suspended and the
cursor frozen until the signal has looked normal for the guard's ``recover_s``), turns
samples into 32 Hz display points and feeds them to the selector at their display
time, so everything downstream is causal on the channel's clock.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from ..clock import Clock
from ..interfaces import EMGChannel
from ..types import EMGChunk, FaultKind, HandFault
from .dsp import BandGains, BandPowerChain, ChainConfig
from .electrode import ElectrodeGuard, ElectrodeState
from .selectors import Activation, FourTargetSelector, Selector

__all__ = ["DisplayFrame", "CursorController"]


@dataclass(frozen=True)
class DisplayFrame:
    """One 32 Hz display point. :ivar t_s: display time, s (channel clock).
    :ivar x, y: cursor, calibrated units. :ivar electrode: the guard's state.
    :ivar p1_v2, p2_v2: band powers of the update this point leads to, V^2."""

    t_s: float
    x: float
    y: float
    electrode: ElectrodeState
    p1_v2: float = 0.0
    p2_v2: float = 0.0


class CursorController:
    """Band-power cursor over one EMG channel.

    :param emg: an open EMG channel (any backend). :param gains: the subject's gains.
    :param clock: the channel's clock (display times are released against it).
    :param config: chain parameters (``sample_rate_hz`` and the site channel are taken
        from ``emg.info`` when omitted). :param selector: the paradigm (default: four targets).
    :param guard: the electrode guard (default thresholds; the rail from
        ``emg.info.limits["voltage_v"]`` when the backend reports one).
    """

    def __init__(self, emg: EMGChannel, gains: BandGains, clock: Clock, *, config: ChainConfig | None = None,
                 selector: Selector | None = None, guard: ElectrodeGuard | None = None, channel: int = 0,
                 mains_hz: float = 60.0) -> None:
        info = emg.info
        self.emg = emg
        self.clock = clock
        self.config = config or ChainConfig(sample_rate_hz=float(info.sample_rate_hz or 2000.0), mains_hz=mains_hz,
                                            channel=channel)
        self.chain = BandPowerChain(self.config, gains)
        self.selector: Selector = selector if selector is not None else FourTargetSelector()
        rail = info.limits.get("voltage_v") if info.limits else None
        self.guard = guard or ElectrodeGuard(rail_v=float(rail[1]) if rail else None)
        self.frames: list[DisplayFrame] = []  # every frame released, for plots
        self.faults: list[HandFault] = []
        self._queue: deque[DisplayFrame] = deque()
        self._t0: float | None = None
        self._xy = (0.0, 0.0)
        self._suspended = False
        self._pending: list[np.ndarray] = []
        self._pending_n = 0

    @property
    def position(self) -> tuple[float, float]:
        """The cursor as last displayed."""
        return self._xy

    @property
    def electrode(self) -> ElectrodeState:
        return self.guard.state

    def poll(self, timeout: float | None = 1.0) -> list[Activation]:
        """Read one chunk, process it, and feed every display point now due to the
        selector; returns the activations produced.

        :raises DeviceTimeoutError: when the channel delivers nothing within ``timeout``.
        """
        chunk = self.emg.read(timeout=timeout)
        self._ingest(chunk)
        take = getattr(self.emg, "take_faults", None)
        if callable(take):
            self.faults.extend(take())
        return self.release(self.clock.now())

    def _ingest(self, chunk: EMGChunk) -> None:
        x = chunk.samples_v[:, self.config.channel]
        state = self.guard.check(x, chunk.sample_rate_hz)
        if state is not ElectrodeState.OK:
            if not self._suspended:
                self._suspended = True
                self._queue.clear()
                self.selector.suspend(chunk.timestamp)
                self.faults.append(HandFault(FaultKind.SENSOR, chunk.timestamp, None, f"electrode: {state.value}"))
            self.frames.append(DisplayFrame(chunk.timestamp, self._xy[0], self._xy[1], state))
            return
        if self._suspended or self._t0 is None:
            # fresh start (or after a fault): the filters must not carry the fault's step
            self._suspended = False
            self.chain.reset()
            self._pending, self._pending_n = [], 0
            self._t0 = chunk.timestamp
        # the chain yields nothing before an update completes, so samples are batched up to
        # the next update boundary (same output, bit for bit; far fewer filter calls)
        self._pending.append(x)
        self._pending_n += x.size
        if self._pending_n < self.chain.samples_to_update:
            return
        out = self.chain.process(np.concatenate(self._pending))
        self._pending, self._pending_n = [], 0
        fs, steps = self.config.sample_rate_hz, self.config.interpolation_points + 1
        for j in range(out.n_updates):
            t_update = self._t0 + out.end_sample[j] / fs
            for i in range(steps):
                xy = out.display_xy[j * steps + i]
                self._queue.append(DisplayFrame(t_update + (i + 1) / self.config.display_hz, float(xy[0]), float(xy[1]),
                                                ElectrodeState.OK, float(out.powers_v2[j, 0]), float(out.powers_v2[j, 1])))

    def release(self, now: float) -> list[Activation]:
        """Feed the selector every queued display point due by ``now``."""
        acts: list[Activation] = []
        while self._queue and self._queue[0].t_s <= now + 1e-9:
            f = self._queue.popleft()
            self._xy = (f.x, f.y)
            self.frames.append(f)
            acts.extend(self.selector.update(f.t_s, (f.x, f.y)))
        return acts
