"""Each rule of the four-target paradigm (seed 002 Sec. IV, Fig. 3) and the scanning one."""

from __future__ import annotations

import pytest

from handctl.cursor.selectors import FourTargetSelector, ScanningSelector, Target, TargetLayout

LAY = TargetLayout(rest_x=0.0, rest_y=0.0, rest_radius=0.3,
                   targets=(Target(1, 1.0, 0.0, 0.2), Target(2, 0.0, 1.0, 0.2), Target(3, 0.7, 0.7, 0.2),
                            Target(4, -0.7, 0.7, 0.2)),
                   lockout_s=4.0, timeout_s=4.0)
REST = (0.0, 0.0)
OUT = (0.5, -0.5)  # outside rest, in no target
FRAME = 1 / 32


def _at(sel: FourTargetSelector | ScanningSelector, t0: float, xy: tuple[float, float], seconds: float) -> tuple[float, list]:
    acts = []
    t = t0
    for _ in range(max(1, round(seconds / FRAME))):
        t += FRAME
        acts += sel.update(t, xy)
    return t, acts


def _pos(inp: int) -> tuple[float, float]:
    tg = LAY.target(inp)
    return (tg.x, tg.y)


def test_nothing_counts_before_the_cursor_was_seen_at_rest() -> None:
    sel = FourTargetSelector(LAY)
    t, acts = _at(sel, 0.0, _pos(1), 1.0)
    t, acts2 = _at(sel, t, REST, 0.5)
    assert acts == acts2 == [] and sel.selected is None
    t, _ = _at(sel, t, _pos(1), 0.2)
    assert sel.selected == 1


def test_hit_selects_and_return_to_rest_activates_once() -> None:
    sel = FourTargetSelector(LAY)
    t, _ = _at(sel, 0.0, REST, 0.5)
    t, acts = _at(sel, t, _pos(2), 0.5)
    assert acts == [] and sel.selected == 2 and sel.state == "selected"
    t, acts = _at(sel, t, REST, 1.0)
    assert [(a.input, a.first) for a in acts] == [(2, True)]  # one-shot: once, however long at rest
    assert sel.state == "idle"


def test_other_targets_are_locked_for_four_seconds_after_a_selection() -> None:
    sel = FourTargetSelector(LAY)
    t, _ = _at(sel, 0.0, REST, 0.5)
    t, _ = _at(sel, t, _pos(1), 0.3)
    assert sel.locked == frozenset({2, 3, 4})
    t, _ = _at(sel, t, OUT, 0.5)
    t, _ = _at(sel, t, _pos(3), 0.5)  # hit within the lock-out: ignored
    assert sel.selected == 1
    t, acts = _at(sel, t, REST, 0.3)
    assert [a.input for a in acts] == [1]  # the selection made first is what activates


def test_not_returning_within_the_timeout_cancels() -> None:
    sel = FourTargetSelector(LAY)
    t, _ = _at(sel, 0.0, REST, 0.5)
    t, _ = _at(sel, t, _pos(1), 0.3)
    t, _ = _at(sel, t, OUT, 4.0)  # stays away: 4 s after the selection it times out
    assert sel.selected is None and [e.kind for e in sel.events][-1] == "timeout"
    t, acts = _at(sel, t, REST, 1.0)
    assert acts == []  # returning later activates nothing
    t, _ = _at(sel, t, _pos(4), 0.3)  # and every target is available again
    assert sel.selected == 4


def test_after_the_lockout_a_new_hit_replaces_the_selection_when_the_timeout_is_longer() -> None:
    sel = FourTargetSelector(TargetLayout(targets=LAY.targets, lockout_s=2.0, timeout_s=6.0))
    t, _ = _at(sel, 0.0, REST, 0.5)
    t, _ = _at(sel, t, _pos(1), 0.3)
    t, _ = _at(sel, t, OUT, 2.0)
    t, _ = _at(sel, t, _pos(2), 0.3)
    assert sel.selected == 2


@pytest.mark.parametrize("inp", [3, 4])
def test_inputs_3_and_4_act_continuously_until_the_cursor_leaves_rest(inp: int) -> None:
    sel = FourTargetSelector(LAY)
    t, _ = _at(sel, 0.0, REST, 0.5)
    t, _ = _at(sel, t, _pos(inp), 0.3)
    t, acts = _at(sel, t, REST, 2.0)
    assert acts[0].input == inp and acts[0].first
    assert all(a.input == inp and not a.first for a in acts[1:])
    assert sum(a.dt_s for a in acts) == pytest.approx(2.0 - FRAME, abs=1e-9)  # covers the whole hold
    t, acts = _at(sel, t, OUT, 0.5)
    assert acts == [] and [e.kind for e in sel.events][-1] == "released"


def test_suspension_cancels_a_selection_and_stops_a_continuous_input() -> None:
    sel = FourTargetSelector(LAY)
    t, _ = _at(sel, 0.0, REST, 0.5)
    t, _ = _at(sel, t, _pos(3), 0.3)
    t, acts = _at(sel, t, REST, 0.5)
    assert acts
    sel.suspend(t)
    t, acts = _at(sel, t, REST, 1.0)  # the frozen cursor sits in rest: no more activations
    assert acts == [] and sel.selected is None
    t, _ = _at(sel, t, _pos(1), 0.2)
    assert sel.selected == 1  # it was seen at rest again, so it works again


def test_scanning_cycles_options_while_held_and_activates_on_release() -> None:
    sel = ScanningSelector(n_options=4, dwell_s=2.0, on_level=0.6, off_level=0.4)
    t, _ = _at(sel, 0.0, (0.0, 0.0), 0.5)
    onset = t + FRAME
    t, acts = _at(sel, t, (0.5, 0.5), 6.5)  # held: options 1, 2, 3, then 4 from 6 s
    assert acts == [] and sel.highlighted(t) == 4
    assert sel.highlighted(onset + 1.9) == 1 and sel.highlighted(onset + 2.1) == 2 and sel.highlighted(onset + 8.1) == 1
    t, acts = _at(sel, t, (0.0, 0.0), 0.2)
    assert (acts[0].input, acts[0].first) == (4, True)
    t, acts = _at(sel, t, (0.0, 0.0), 1.0)
    assert acts and all(a.input == 4 and not a.first for a in acts)  # continuous until the next contraction
    t, acts = _at(sel, t, (0.5, 0.5), 0.5)
    assert acts == []


def test_scanning_one_shot() -> None:
    sel = ScanningSelector()
    t, _ = _at(sel, 0.0, (0.0, 0.0), 0.5)
    t, _ = _at(sel, t, (0.5, 0.5), 1.0)
    t, acts = _at(sel, t, (0.0, 0.0), 2.0)
    assert [a.input for a in acts] == [1]
