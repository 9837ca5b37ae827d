"""Machinery shared by the in-process fakes: URL construction and sample timing."""

from __future__ import annotations

from typing import Any, ClassVar, Generic, TypeVar

import numpy as np
from pydantic import Field

from ...clock import Clock
from ...config import BackendConfig
from ...errors import ConfigError, DeviceTimeoutError
from ...lifecycle import SensorBase
from ...registry import BackendURL, config_from_url
from ..world import SimWorld, wait_until

__all__ = ["SimConfig", "SimBackend", "SampledSensor", "counter_rng", "CounterStreams"]

FrameT = TypeVar("FrameT")
_S = TypeVar("_S", bound="SimBackend")

# Sample instants are t0 + k * period; this guards the floor() against rounding when the
# clock sits exactly on an instant.
_EPS = 1e-9


def counter_rng(key: int, counter: int) -> np.random.Generator:
    """A generator for sample ``counter`` of a stream ``key`` (counter-based Philox).

    Sample k's noise then depends on k alone, not on how many samples a reader skipped.
    ``counter`` goes in the top 64-bit word of Philox's 256-bit counter, and draws advance
    the bottom word, so the streams of two counters never overlap (with ``counter`` in the
    bottom word, stream k + 1 would be stream k shifted by one block of four values).

    :param key: stream key, 0 <= key < 2**128.
    :param counter: sample or block index, 0 <= counter < 2**64.
    """
    return np.random.Generator(np.random.Philox(key=key, counter=int(counter) << 192))


class CounterStreams:
    """:func:`counter_rng` for one ``key`` without building a generator per counter.

    ``at(k)`` rewinds one shared Philox to the state ``counter_rng(key, k)`` starts in
    (counter ``k << 192``, empty output buffer) and returns its generator, so the draws
    that follow are bit for bit those of ``counter_rng(key, k)``. Constructing a Philox
    and a Generator costs about three times as much as setting the state, and a fake
    draws one short block per counter. The returned generator is valid until the next
    ``at`` call on the same object.

    :param key: stream key, 0 <= key < 2**128.
    """

    def __init__(self, key: int) -> None:
        self._bits = np.random.Philox(key=key)
        self._gen = np.random.Generator(self._bits)
        self._state = self._bits.state  # a template: the counter words are rewritten per call
        self._counter = self._state["state"]["counter"]

    def at(self, counter: int) -> np.random.Generator:
        """The generator positioned at the start of stream ``counter`` (0 <= counter < 2**64)."""
        self._counter[:3] = 0
        self._counter[3] = counter
        self._bits.state = self._state  # buffer_pos 4, no cached uint32: as freshly built
        return self._gen


class SimConfig(BackendConfig):
    """Options every fake takes."""

    seed: int = Field(0, ge=0, description="stream seed; combined with the world seed")


class SimBackend:
    """``from_url`` for fakes: ``sim://<name>?options``, with ``world=`` / ``clock=`` kwargs."""

    interface: ClassVar[str]
    url_form: ClassVar[str]
    description: ClassVar[str] = ""
    Config: ClassVar[type[SimConfig]] = SimConfig

    @classmethod
    def from_url(cls: type[_S], url: BackendURL, *, world: SimWorld | None = None,
                 clock: Clock | None = None, **kwargs: Any) -> _S:
        # a fake's only path is its variant name (``sim://hand/allegro``), as in its url_form
        variant = cls.url_form.split("?")[0].split("://", 1)[1].partition("/")[2]
        if url.path.strip("/") not in ("", variant):
            from ...errors import ConfigError

            raise ConfigError(f"{url.raw!r}: this fake takes no path but its variant; expected {cls.url_form}")
        config = config_from_url(cls.Config, url, cls.url_form)
        return cls(config, world=world, clock=clock, **kwargs)  # type: ignore[call-arg]

    @staticmethod
    def _world(config: SimConfig, world: SimWorld | None, clock: Clock | None) -> SimWorld:
        if world is None:
            return SimWorld(seed=config.seed, clock=clock)
        if clock is not None and clock is not world.clock:
            raise ConfigError("pass either world= or clock=, not a clock that differs from the world's")
        return world


class SampledSensor(SensorBase[FrameT], Generic[FrameT]):
    """A sensor producing a frame every ``period_s``, sample k at ``t_open + k * period_s``.

    ``read()`` returns the newest sample not yet returned (older ones are dropped, as a
    register that holds its last value would), or waits for the next one. Waiting on a
    :class:`SimClock` advances it, so a controller loop runs faster than real time.
    """

    period_s: float

    def _open(self) -> None:
        self._t0 = self.clock.now()
        self._last_k = 0

    def _sample_time(self, k: int) -> float:
        return self._t0 + k * self.period_s

    def _read(self, timeout: float | None) -> FrameT:
        now = self.clock.now()
        k = int((now - self._t0) / self.period_s + _EPS)
        if k <= self._last_k:
            k = self._last_k + 1
            due = self._sample_time(k)
            if timeout is not None and due - now > timeout + _EPS:
                wait_until(self.clock, now + timeout)
                raise DeviceTimeoutError(
                    f"{self._info.backend}: no new frame within {timeout:g} s (next one due in {due - now:.4f} s)"
                )
            wait_until(self.clock, due)
        self._last_k = k
        return self._frame(k, self._sample_time(k))

    def _frame(self, k: int, t: float) -> FrameT:
        """Build sample ``k`` taken at time ``t`` (hook)."""
        raise NotImplementedError
