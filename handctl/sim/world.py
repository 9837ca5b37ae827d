"""The shared simulated world: one clock, one seed, the subject and the bodies in it.

Fakes opened with the same :class:`SimWorld` see each other: the EMG and FSR fakes read
the subject's muscle activation, the proximity fake sees the fake hand's closure, the pose
fake follows the world's wrist. Later subsystems (the hand-object scene, the forearm
model, the camera scene) attach themselves to the world as attributes; nothing lives in
module globals.
"""

from __future__ import annotations

import math
import zlib
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..clock import Clock, SimClock
from ..errors import ConfigError

if TYPE_CHECKING:
    from .fakes.hand import SimHand

__all__ = ["SimWorld", "SimSubject", "Contraction", "wait_until"]


def wait_until(clock: Clock, when: float) -> None:
    """Let time reach ``when``: exactly, on a :class:`SimClock`; by sleeping otherwise."""
    if isinstance(clock, SimClock):
        clock.advance_to(when)
    else:
        clock.sleep(when - clock.now())


@dataclass(frozen=True)
class Contraction:
    """One muscle contraction of the simulated subject.

    :ivar onset_s: start, s. :ivar offset_s: end, s. :ivar level: 0..1 of maximum voluntary contraction.
    """

    onset_s: float
    offset_s: float
    level: float


class SimSubject:
    """The person wearing the devices: a seeded schedule of muscle contractions.

    Activation rises and falls with a smooth (raised-cosine) edge of ``edge_s``; the
    schedule alternates rest and contraction intervals drawn from the ranges below and
    is generated lazily, in order, so it does not depend on how it is queried.

    :param rng: the subject's own random stream.
    :param contractions: a fixed schedule instead of a random one.
    :param rest_s: (min, max) rest between contractions, s.
    :param hold_s: (min, max) contraction length, s.
    :param level: (min, max) contraction level, 0..1.
    :param first_onset_s: the random schedule starts after this much rest.
    """

    def __init__(
        self,
        rng: np.random.Generator,
        *,
        contractions: list[Contraction] | None = None,
        rest_s: tuple[float, float] = (1.5, 3.0),
        hold_s: tuple[float, float] = (1.0, 2.5),
        level: tuple[float, float] = (0.4, 1.0),
        first_onset_s: float = 1.0,
        edge_s: float = 0.05,
    ) -> None:
        self._rng = rng
        self._fixed = contractions is not None
        self._schedule: list[Contraction] = sorted(contractions or [], key=lambda c: c.onset_s)
        self._rest_s, self._hold_s, self._level = rest_s, hold_s, level
        self._horizon = first_onset_s
        self.edge_s = edge_s

    def contractions_until(self, t: float) -> list[Contraction]:
        """Every contraction with onset before ``t`` (s), generating the schedule as needed."""
        while not self._fixed and self._horizon <= t:
            hold = float(self._rng.uniform(*self._hold_s))
            lvl = float(self._rng.uniform(*self._level))
            self._schedule.append(Contraction(self._horizon, self._horizon + hold, lvl))
            self._horizon += hold + float(self._rng.uniform(*self._rest_s))
        return [c for c in self._schedule if c.onset_s < t]

    def activation(self, t: ArrayLike) -> NDArray[np.float64]:
        """Activation 0..1 at times ``t`` (s), vectorised."""
        times = np.atleast_1d(np.asarray(t, dtype=np.float64))
        out = np.zeros_like(times)
        if times.size == 0:
            return out
        edge = self.edge_s
        t_lo, t_hi = float(times.min()), float(times.max())
        for c in self.contractions_until(t_hi):
            # A contraction that ends before the first time or starts after the last adds
            # exactly 0 there (its shape clips to 0); skipping it changes no bit.
            if c.offset_s <= t_lo or c.onset_s >= t_hi:
                continue
            if t_lo - c.onset_s >= edge and c.offset_s - t_hi >= edge:
                # every time on the plateau: rise and fall both clip to exactly 1 (the
                # division is monotonic), so every sample gets the shape-1 value below
                out = np.maximum(out, c.level * 0.5 * (1.0 - np.cos(np.float64(math.pi))))
                continue
            rise = np.clip((times - c.onset_s) / edge, 0.0, 1.0)
            fall = np.clip((c.offset_s - times) / edge, 0.0, 1.0)
            shape = np.minimum(rise, fall)
            out = np.maximum(out, c.level * 0.5 * (1.0 - np.cos(math.pi * shape)))
        return out


class SimWorld:
    """Clock, seed and shared state of one simulation.

    :param seed: root seed; every device draws its own stream with :meth:`rng`, so adding
        a device does not change what the others produce.
    :param clock: a :class:`SimClock` (a fresh one at t = 0 by default). Passing a
        :class:`~handctl.clock.WallClock` runs the fakes in real time.
    """

    def __init__(self, seed: int = 0, clock: Clock | None = None) -> None:
        if not isinstance(seed, (int, np.integer)) or seed < 0:
            raise ConfigError(f"seed must be a non-negative integer, got {seed!r}")
        self.seed = int(seed)
        self.clock: Clock = clock if clock is not None else SimClock()
        self.subject = SimSubject(self.rng("subject"))
        self.hands: dict[str, SimHand] = {}
        #: distance from the palm to the object, mm (``inf``: nothing in reach); the
        #: scene subsystem replaces this simple model with ray casting
        self.object_distance_mm: float = 60.0
        #: wrist trajectory ``t -> (position_m (3,), orientation_xyzw (4,))``
        self.wrist_path: Callable[[float], tuple[NDArray[np.float64], NDArray[np.float64]]] = _reach_cycle
        #: per-digit closure 0..1 at which an obstacle stops the digit (``None``: free)
        self.obstacles: dict[str, float] = {}
        #: extension point for later subsystems (scene, forearm, camera scene)
        self.extensions: dict[str, Any] = {}

    def rng(self, name: str) -> np.random.Generator:
        """A random stream for ``name``, fixed by the world seed and the name alone."""
        return np.random.default_rng(np.random.SeedSequence([self.seed, zlib.crc32(name.encode("utf-8"))]))

    def now(self) -> float:
        return self.clock.now()

    def advance(self, seconds: float) -> None:
        """Advance the world's clock (must be a :class:`SimClock`)."""
        if not isinstance(self.clock, SimClock):
            raise TypeError("advance() needs a SimClock; this world runs on " + repr(self.clock))
        self.clock.advance(seconds)

    @property
    def hand(self) -> SimHand | None:
        """The first fake hand opened in this world, if any."""
        return next(iter(self.hands.values()), None)

    def __repr__(self) -> str:
        return f"SimWorld(seed={self.seed}, clock={self.clock!r})"


def _reach_cycle(t: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Default wrist motion: a 4 s cycle of 0.3 m minimum-jerk reaches out and back."""
    period, reach_m = 4.0, 0.3
    phase = (t % period) / (period / 2.0)
    tau = phase if phase <= 1.0 else 2.0 - phase
    s = 10 * tau**3 - 15 * tau**4 + 6 * tau**5
    return np.array([reach_m * s, 0.0, 0.0]), np.array([0.0, 0.0, 0.0, 1.0])
