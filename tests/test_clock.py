import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from handctl.clock import SimClock, WallClock


def test_simclock_stands_still_until_advanced() -> None:
    clock = SimClock(start=5.0)
    assert clock.now() == 5.0
    clock.advance(0.25)
    assert clock.now() == 5.25
    clock.sleep(0.75)
    assert clock.now() == 6.0


def test_callbacks_run_in_time_order_and_see_their_own_time() -> None:
    clock = SimClock()
    seen: list[tuple[str, float]] = []
    clock.call_at(0.3, lambda: seen.append(("c", clock.now())))
    clock.call_at(0.1, lambda: seen.append(("a", clock.now())))
    clock.call_later(0.2, lambda: seen.append(("b", clock.now())))
    clock.advance(0.25)
    assert seen == [("a", 0.1), ("b", 0.2)]
    clock.advance(1.0)
    assert seen[-1] == ("c", 0.3)
    assert clock.now() == 1.25


def test_callback_can_reschedule_itself_periodically() -> None:
    clock = SimClock()
    ticks: list[float] = []

    def tick() -> None:
        ticks.append(clock.now())
        clock.call_later(0.02, tick)

    clock.call_at(0.0, tick)
    clock.advance(0.1)
    assert len(ticks) == 6 and math.isclose(ticks[-1], 0.1)


def test_cancelled_timer_does_not_run() -> None:
    clock = SimClock()
    ran = []
    handle = clock.call_at(1.0, lambda: ran.append(1))
    handle.cancel()
    clock.advance(2.0)
    assert ran == [] and clock.next_timer() is None


@pytest.mark.parametrize("bad", [-0.1, float("nan"), float("inf")])
def test_advance_rejects_bad_steps(bad: float) -> None:
    with pytest.raises(ValueError):
        SimClock().advance(bad)


def test_wallclock_is_monotonic() -> None:
    clock = WallClock()
    a = clock.now()
    clock.sleep(0.001)
    assert clock.now() > a


@pytest.mark.parametrize("bad", [float("nan"), float("inf")])
def test_advance_to_rejects_non_finite_times(bad: float) -> None:
    clock = SimClock()

    def tick() -> None:
        clock.call_later(0.01, tick)  # a periodic emulator frame: advancing to inf would spin forever

    clock.call_later(0.01, tick)
    with pytest.raises(ValueError):
        clock.advance_to(bad)
    assert clock.now() == 0.0


@settings(max_examples=50, deadline=None)
@given(times=st.lists(st.sampled_from([0.0, 0.5, 1.0, 1.0, 2.5, 3.0]), min_size=1, max_size=30),
       cancel=st.lists(st.booleans(), min_size=30, max_size=30), stops=st.lists(st.floats(0.0, 4.0), max_size=5))
def test_sim_clock_runs_timers_in_time_then_scheduling_order(times: list[float], cancel: list[bool],
                                                              stops: list[float]) -> None:
    # the reference order: sorted by (time, order of call_at), cancelled ones left out
    clock = SimClock()
    ran: list[tuple[int, float]] = []
    handles = [clock.call_at(t, lambda i=i: ran.append((i, clock.now()))) for i, t in enumerate(times)]
    for h, c in zip(handles, cancel):
        if c:
            h.cancel()
    for stop in sorted(stops) + [4.0]:
        clock.advance_to(stop)
    want = sorted((t, i) for i, (t, c) in enumerate(zip(times, cancel)) if not c)
    assert ran == [(i, t) for t, i in want]
    assert clock.next_timer() is None
