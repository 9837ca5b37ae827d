"""FSR blocks from the serial bridge: where a block starts, what a read returns, and the
vectorised decode against the frame-by-frame reference."""

from __future__ import annotations

import struct

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from handctl.drivers.bridge.link import TickMapper
from handctl.drivers.fsrband.codec import FSRBandLayout, FSRBandProtocol
from handctl.drivers.fsrband.driver import FSRBandSerial
from handctl.errors import ProtocolError
from handctl.sim import SimWorld
from handctl.sim.fsrband.emulator import make_fsrband_port

PROTO = FSRBandProtocol()


def _bands(**kw: object) -> tuple[FSRBandSerial, SimWorld]:
    world = SimWorld(seed=5)
    port = make_fsrband_port(world, seed=5)
    return FSRBandSerial(port=port, clock=world.clock, **kw), world  # type: ignore[arg-type]


def test_a_read_returns_everything_waiting_but_never_across_a_vin_change() -> None:
    bands, world = _bands()
    with bands:
        bands.read(timeout=1)
        world.advance(0.02)  # 20 samples at 0.1 V wait
        bands.set_excitation("SBe", 0.5)  # the samples that arrive while the ACK is awaited are still at 0.1 V
        world.advance(0.02)  # then 20 at 0.5 V
        old, new = bands.read(timeout=1), bands.read(timeout=0)
    assert old.n_samples >= 20 and np.all(old.excitation_v[:8] == pytest.approx(0.1, abs=1e-3))
    assert new.n_samples >= 19 and np.all(new.excitation_v[:8] == pytest.approx(0.5, abs=5.0 / 4095))  # DAC steps
    assert np.all(new.excitation_v[8:] == pytest.approx(0.1, abs=1e-3))
    assert new.timestamp == pytest.approx(old.last_timestamp + 1e-3, abs=2e-6)  # contiguous, only cut


def test_block_samples_makes_a_read_wait_for_a_whole_block() -> None:
    bands, world = _bands(block_samples=50)
    with bands:
        blocks = [bands.read(timeout=1) for _ in range(20)]
    sizes = [b.n_samples for b in blocks]
    assert all(45 <= n <= 55 for n in sizes) and sum(sizes[1:]) == 50 * 19  # one read per 50 samples
    times = np.concatenate([b.sample_times() for b in blocks])
    assert np.diff(times) == pytest.approx(np.full(times.size - 1, 1e-3), abs=2e-6)


def test_block_samples_never_waits_past_the_timeout() -> None:
    bands, world = _bands(block_samples=100)
    with bands:
        bands.read(timeout=1)
        t0 = world.clock.now()
        f = bands.read(timeout=0.02)
        assert world.clock.now() - t0 <= 0.02 + 1e-9 and 15 <= f.n_samples <= 25


@settings(max_examples=50, deadline=None)
@given(sensors=st.lists(st.integers(1, 12), min_size=1, max_size=3), data=st.data())
def test_property_batch_decode_is_frame_by_frame_decode(sensors: list[int], data: st.DataObject) -> None:
    layout = FSRBandLayout(tuple(sensors))
    m = data.draw(st.integers(1, 20))
    payloads = []
    for _ in range(m):
        tick = data.draw(st.integers(0, 2**32 - 1))
        vin = data.draw(st.lists(st.integers(0, 5000), min_size=len(sensors), max_size=len(sensors)))
        counts = data.draw(st.lists(st.integers(0, 4095), min_size=layout.n_sensors, max_size=layout.n_sensors))
        payloads.append(struct.pack("<I", tick) + struct.pack(f"<{len(vin)}H", *vin) + struct.pack(f"<{len(counts)}H", *counts))
    tick, vin_mv, counts = PROTO.decode_samples_batch(b"".join(payloads), layout)
    for k, p in enumerate(payloads):
        ref = PROTO.decode_samples(p, layout)  # the frame-by-frame reference
        assert (int(tick[k]), vin_mv[k].tolist(), counts[k].tolist()) == (ref.tick, ref.vin_mv.tolist(), ref.counts.tolist())
    with pytest.raises(ProtocolError):
        PROTO.decode_samples_batch(b"".join(payloads) + b"\x00", layout)


@settings(max_examples=50, deadline=None)
@given(steps=st.lists(st.lists(st.tuples(st.integers(0, 3000), st.floats(0, 0.01)), min_size=1, max_size=30),
                      min_size=1, max_size=6),
       start=st.integers(0, 2**32 - 1))
def test_property_array_tick_mapping_is_the_per_frame_mapping(steps: list[list[tuple[int, float]]], start: int) -> None:
    ref, fast = TickMapper(1_000_000), TickMapper(1_000_000)  # the per-frame loop is the reference
    tick, host = start, 5.0
    for batch in steps:
        ticks, arrivals = [], []
        for dt, lag in batch:
            tick = (tick + dt) % (1 << 32)  # wraps
            host += dt / 1e6
            ticks.append(tick)
            arrivals.append(host + lag)
        want = ref.to_host(ticks, arrivals)
        got = fast.to_host_array(np.array(ticks, dtype=np.int64), np.array(arrivals))
        assert got.tolist() == want  # bit for bit


@settings(max_examples=60, deadline=None)
@given(batches=st.lists(st.tuples(st.lists(st.integers(0, 3000), min_size=1, max_size=30), st.floats(0, 0.01),
                                  st.booleans()), min_size=1, max_size=6),
       start=st.integers(0, 2**32 - 1), tick_hz=st.sampled_from([1_000_000, 32768, 1000]))
def test_property_one_arrival_and_first_stamp_paths_are_the_per_frame_mapping(
        batches: list[tuple[list[int], float, bool]], start: int, tick_hz: int) -> None:
    """The shortcuts the band driver takes for a read whose frames arrived together (one
    arrival time; only the first frame's stamp when the block has no cut), with u32 steps
    passed in, leave the same stamps and the same state as the per-frame loop."""
    ref, array, first = TickMapper(tick_hz), TickMapper(tick_hz), TickMapper(tick_hz)
    tick, host = start, 5.0
    for dts, lag, whole in batches:
        ticks = []
        for dt in dts:
            tick = (tick + dt) % (1 << 32)  # wraps
            ticks.append(tick)
        host += sum(dts) / tick_hz + lag
        want = ref.to_host(ticks, [host] * len(ticks))
        u32 = np.array(ticks, dtype=np.uint32)
        steps = u32[1:] - u32[:-1]
        got = array.to_host_array(u32, host, steps=steps if whole else None)
        assert got.tolist() == want  # bit for bit
        assert first.to_host_first(ticks[0], ticks[-1], steps, host) == want[0]
    for m in (array, first):
        assert vars(m) == vars(ref)
