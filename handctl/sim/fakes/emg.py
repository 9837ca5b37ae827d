"""``sim://emg``: fake surface EMG driven by the world's subject.

Each channel is amplitude-modulated Gaussian noise, the standard first-order model of
surface EMG: ``x(t) = (noise_floor + gain * activation(t)) * n(t)`` with ``n`` white,
unit variance. Samples arrive in blocks of ``block_samples`` (as from a serial ADC or an
LSL chunk); block k depends only on the seed and k.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
from pydantic import Field

from ...clock import Clock
from ...errors import DeviceTimeoutError
from ...lifecycle import SensorBase
from ...registry import url_form_of
from ...types import DeviceInfo, EMGChunk
from ..world import SimWorld, wait_until
from .base import SimBackend, SimConfig, counter_rng

__all__ = ["SimEMG", "SimEMGConfig"]


class SimEMGConfig(SimConfig):
    channels: int = Field(1, ge=1, le=64, description="number of electrodes")
    sample_rate_hz: float = Field(1000.0, gt=0, le=20000)
    block_samples: int = Field(20, ge=1, le=10000, description="samples per delivered block")
    noise_floor_v: float = Field(5e-6, ge=0, description="RMS at rest, V")
    gain_v: float = Field(5e-4, ge=0, description="RMS at full contraction, V")


class SimEMG(SimBackend, SensorBase[EMGChunk]):
    """Fake EMG; ``read()`` returns every complete block since the last read."""

    interface: ClassVar[str] = "EMGChannel"
    url_form: ClassVar[str] = url_form_of("sim://emg")
    description: ClassVar[str] = "fake surface EMG"
    Config = SimEMGConfig

    def __init__(self, config: SimEMGConfig | None = None, *, world: SimWorld | None = None,
                 clock: Clock | None = None, **options: Any) -> None:
        self.config = config if config is not None else SimEMGConfig(**options)
        self.world = self._world(self.config, world, clock)
        super().__init__(clock=self.world.clock)
        c = self.config
        self._info = DeviceInfo(
            interface="EMGChannel", backend="sim://emg", model="simulated sEMG",
            channels=tuple(f"emg{i}" for i in range(c.channels)), units="V", sample_rate_hz=c.sample_rate_hz,
            extra={"block_samples": c.block_samples},
        )
        self._key = int(self.world.rng(f"sim://emg/{c.seed}").integers(2**63))
        # Each channel sees the activation with its own fixed weight.
        self._weights = 0.6 + 0.4 * self.world.rng(f"sim://emg/{c.seed}/weights").random(c.channels)

    def _open(self) -> None:
        self._t0 = self.clock.now()
        self._blocks_done = 0

    def _block_end(self, k: int) -> float:
        return self._t0 + (k + 1) * self.config.block_samples / self.config.sample_rate_hz

    def _read(self, timeout: float | None) -> EMGChunk:
        c = self.config
        now = self.clock.now()
        ready = int((now - self._t0) * c.sample_rate_hz / c.block_samples + 1e-9)
        if ready <= self._blocks_done:
            due = self._block_end(self._blocks_done)
            if timeout is not None and due - now > timeout + 1e-9:
                wait_until(self.clock, now + timeout)
                raise DeviceTimeoutError(f"sim://emg: no samples within {timeout:g} s")
            wait_until(self.clock, due)
            ready = self._blocks_done + 1
        blocks = [self._block(k) for k in range(self._blocks_done, ready)]
        first = self._t0 + self._blocks_done * c.block_samples / c.sample_rate_hz
        self._blocks_done = ready
        return EMGChunk(timestamp=first, samples_v=np.concatenate(blocks, axis=0), sample_rate_hz=c.sample_rate_hz)

    def _block(self, k: int) -> np.ndarray:
        c = self.config
        n = c.block_samples
        t = self._t0 + (k * n + np.arange(n)) / c.sample_rate_hz
        amplitude = c.noise_floor_v + c.gain_v * self.world.subject.activation(t)
        noise = counter_rng(self._key, k).standard_normal((n, c.channels))
        return noise * amplitude[:, None] * self._weights[None, :]
