"""The FMG session decides the same whatever block size ``sim://fsr`` delivers in the live run.

The trials and ``demo fmg`` read the live run in 50-sample blocks instead of one sample (or
ten) at a time. A block's samples must give exactly the windows, decisions, features and,
with a glove, the glove commands and readings that one-sample reads give: the glove is read
at the window's last sample only if a block ends there, so with a glove the block must
divide the window step's grid (1, 10, 50), without one any block size (7 too) must do.
The commands' JSON is compared with what the same tree prints reading as main did.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from handctl.cli.experiments.fmg_trials import follow_cues
from handctl.fmg.session import RULE_SETS, CueTiming, FMGSession, SessionLog, calibration_cues
from handctl.sim import SimWorld
from handctl.sim.fakes.fsr import SimFSRBand
from handctl.sim.fakes.glove import SimSEMGlove
from handctl.sim.forearm import OBJECTS, Forearm, ForearmSubject, TaskScript, attach


def _session(live_block: int, glove: bool, seed: int = 11) -> SessionLog:
    timing = CueTiming(settle_s=0.5, measure_s=0.5, calibrate_s=2.0, rest_s=2.0)
    params = dict(RULE_SETS["improved"])
    world = SimWorld(seed=seed)
    subject = ForearmSubject.draw(world.rng("subject"))
    rng = world.rng("script")
    script = follow_cues(TaskScript(), calibration_cues(timing, params["rest_posture"]), subject)  # type: ignore[arg-type]
    script.cue("open", 1.0, subject)
    script.open_close_trials(1, subject, rng)
    script.grasp_trials(OBJECTS["2.3kg"], 1, subject, rng)
    attach(world, Forearm(subject, script, world.rng("donning")))
    fsr = SimFSRBand(world=world, seed=1, block_samples=1)
    hand = SimSEMGlove(world=world, seed=1) if glove else None
    with fsr:
        if hand is not None:
            hand.open()
        session = FMGSession(fsr, hand, timing=timing, **params)  # type: ignore[arg-type]
        session.calibrate()
        if hand is not None:
            hand.enable()
        fsr.set_block_samples(live_block)
        log = session.run(script.end_s - world.now() - 0.2)
        if hand is not None:
            hand.close()
    return log


def _same(a: SessionLog, b: SessionLog) -> None:
    assert len(a.label) == len(b.label) > 50
    assert a.label == b.label
    assert np.array_equal(np.asarray(a.rms), np.asarray(b.rms))
    assert np.array_equal(np.asarray(a.slope), np.asarray(b.slope), equal_nan=True)
    # a window's time: the fake's ``t0 + k / rate`` for a one-sample frame, ``timestamp + i /
    # rate`` of a block; they may differ in the last bit, never by a sample
    assert np.allclose(a.t, b.t, rtol=0, atol=1e-12)
    assert [(s.mode, s.saturated) for s in a.assist] == [(s.mode, s.saturated) for s in b.assist]
    assert np.array_equal(np.asarray(a.force_n), np.asarray(b.force_n))
    assert np.array_equal(np.asarray(a.level), np.asarray(b.level))


def test_live_blocks_of_any_size_give_the_one_sample_session() -> None:
    one = _session(1, glove=False)
    for n in (7, 10, 50):
        _same(one, _session(n, glove=False))


def test_with_a_glove_blocks_that_end_on_every_window_give_the_one_sample_session() -> None:
    one = _session(1, glove=True)
    assert one.force_n and max(one.level) > 0  # the glove did assist
    for n in (10, 50):
        _same(one, _session(n, glove=True))


def test_set_block_samples_changes_only_the_blocks() -> None:
    world = SimWorld(seed=2)
    with SimFSRBand(world=world, seed=0, block_samples=1) as fsr:
        first = [fsr.read(timeout=1.0) for _ in range(13)]
        fsr.set_block_samples(25)
        assert fsr.block_samples == 25 and fsr.info.extra["block_samples"] == 25
        later = [fsr.read(timeout=1.0) for _ in range(3)]
    assert [f.n_samples for f in later] == [25, 25, 25]
    assert later[0].timestamp == pytest.approx(first[-1].timestamp + 1e-3, abs=1e-12)  # no sample skipped
    with SimFSRBand(world=SimWorld(seed=2), seed=0, block_samples=88) as fsr:
        whole = fsr.read(timeout=1.0)
    assert np.array_equal(np.vstack([f.voltage_v for f in first + later]), whole.voltage_v)
    with pytest.raises(Exception, match="1..10000"):
        SimFSRBand(world=SimWorld(seed=2)).set_block_samples(0)


@pytest.mark.slow
def test_fmg_evaluate_prints_the_same_bytes_as_with_one_sample_reads(monkeypatch: pytest.MonkeyPatch) -> None:
    """The trials as main ran them (one-sample blocks throughout) and as now (live run in 50s):
    the same JSON. (On this branch's base, 38abe63, both also equal main's own output.)"""
    from handctl.cli import fmg
    from handctl.cli.experiments import fmg_trials

    def printed() -> str:
        return json.dumps(fmg.evaluate(0, subjects=1, repetitions=2, placement_repetitions=2, show_progress=False),
                          sort_keys=True)

    now = printed()
    monkeypatch.setattr(fmg_trials, "LIVE_BLOCK_SAMPLES", 1)
    assert printed() == now


@pytest.mark.slow
def test_demo_fmg_prints_the_same_bytes_as_with_its_native_blocks(monkeypatch: pytest.MonkeyPatch) -> None:
    from handctl.cli import demo_fmg

    now = json.dumps(demo_fmg.run_demo(0), sort_keys=True)
    monkeypatch.setattr(demo_fmg, "_read_bigger_blocks", lambda fsr, block: None)
    assert json.dumps(demo_fmg.run_demo(0), sort_keys=True) == now
