"""Seed 002's evaluation on a simulated subject (``handctl cursor evaluate``, ``demo cursor``).

A session is: a fresh :class:`~handctl.sim.SimWorld`, ``sim://emg?mode=bandpower`` as the
subject's single site, gain calibration through the real chain (two comfortable-maximum
holds), the :class:`~handctl.cursor.controller.CursorController` with the chosen
paradigm, and a :class:`~.cursor_user.SimulatedUser`. Two tasks:

- **grasps** (Table I): the seed's three attempts in turn (detergent refined on-line,
  shaving gel refined, detergent from the pre-planned list) through the seven-stage
  pipeline, then the confirmed grip runs on ``sim://hand``; per grasp the time, inputs,
  time-outs and mistaken selections;
- **targets** (the seed's prior-work comparison): cued cursor-to-target trials, time from
  cue to activation and accuracy per target.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ...cursor.calibration import calibrate_gains
from ...cursor.controller import CursorController, DisplayFrame
from ...cursor.dsp import BandGains, ChainConfig
from ...cursor.grasps import GraspCandidate, SceneObject, TableScene, angle_deg, demonstration_rotation
from ...cursor.pipeline import BACK_INPUT, GraspPipeline, Stage, Transition
from ...cursor.selectors import Activation, FourTargetSelector, ScanningSelector, Selector
from ...sim import SimWorld
from ...sim.fakes.emg import SimEMG
from .cursor_user import SimulatedUser, UserSkill

__all__ = ["CursorSession", "GraspTask", "TASKS", "SEED_TABLE_I", "SEED_PRIOR_WORK", "build_session",
           "run_grasp", "run_targets", "default_scene"]

#: seed 002, Table I: time s, inputs, time-outs, mistaken selections (all three succeeded)
SEED_TABLE_I = {"detergent_1": (564, 14, 14, 2), "detergent_2": (609, 9, 50, 0), "shaving_gel": (910, 12, 11, 1)}
#: seed 002 Sec. IV on its ref. [2]: 1-D scanning ~8 s to the 4th option at 100 %; 2-D
#: (3 targets) under 5 s with ~75 % for the worst target
SEED_PRIOR_WORK = {"scanning_time_to_4th_s": 8.0, "scanning_accuracy": 1.0, "two_d_time_s_below": 5.0,
                   "two_d_worst_accuracy": 0.75}


@dataclass(frozen=True)
class GraspTask:
    """One attempt: :ivar label: name in the results. :ivar object: what to grasp.
    :ivar refine: use the on-line planner (else take a pre-planned grasp).
    :ivar azimuth_deg, elevation_deg: the approach the user wants (palm normal).
    :ivar tolerance_deg: how close a grasp must be to it to be accepted."""

    label: str
    object: str
    refine: bool
    azimuth_deg: float
    elevation_deg: float
    tolerance_deg: float = 25.0

    @property
    def desired(self) -> np.ndarray:
        az, el = math.radians(self.azimuth_deg), math.radians(self.elevation_deg)
        return np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])


#: the seed's three attempts (Sec. VI-A-2)
TASKS = (GraspTask("detergent_1", "detergent", True, 65.0, -20.0),
         GraspTask("shaving_gel", "shaving_gel", True, 110.0, -35.0),
         GraspTask("detergent_2", "detergent", False, 90.0, 0.0, 35.0))


def default_scene() -> TableScene:
    """A cluttered table like the seed's: the two targets among other household objects."""
    return TableScene(objects=(
        SceneObject("mug", -0.22, 0.05, 0.045, 0.10, "cylinder"),
        SceneObject("detergent", 0.0, 0.08, 0.07, 0.28, "cylinder"),
        SceneObject("cereal_box", 0.2, 0.16, 0.06, 0.30, "box"),
        SceneObject("shaving_gel", 0.17, -0.04, 0.03, 0.17, "cylinder"),
    ))


@dataclass
class CursorSession:
    """One subject at the cursor: world, EMG fake, controller, user."""

    world: SimWorld
    emg: SimEMG
    controller: CursorController
    user: SimulatedUser
    gains: BandGains
    paradigm: str
    frames_seen: int = 0
    timeline: list[tuple[float, str]] = field(default_factory=list)

    @property
    def selector(self) -> Selector:
        return self.controller.selector

    def now(self) -> float:
        return self.world.clock.now()

    def step(self) -> list[Activation]:
        """One EMG block: process, release due frames, let the user see and act."""
        acts = self.controller.poll(timeout=1.0)
        frames = self.controller.frames
        for f in frames[self.frames_seen:]:
            self.user.observe(f)
        self.frames_seen = len(frames)
        self.user.act(self.now())
        return acts

    def run(self, seconds: float) -> Iterator[Activation]:
        end = self.now() + seconds
        while self.now() < end:
            yield from self.step()


def _calibrate(world: SimWorld, emg: SimEMG, config: ChainConfig, hold_s: float = 5.0) -> BandGains:
    """The subject holds a comfortable maximum in band 1, rests, then band 2."""
    def hold(p1: float, p2: float) -> np.ndarray:
        emg.command_powers(p1, p2)
        chunks, end = [], world.clock.now() + hold_s
        while world.clock.now() < end:
            chunks.append(emg.read(timeout=1.0).samples_v[:, 0])
        return np.concatenate(chunks)

    rest = 0.05
    b1 = hold(1.0, rest)
    hold(rest, rest)
    b2 = hold(rest, 1.0)
    emg.command_powers(rest, rest)
    return calibrate_gains(b1, b2, config, settle_s=1.5)


def build_session(seed: int, paradigm: str = "four-target", *, skill: UserSkill | None = None, mains_hz: float = 60.0,
                  sample_rate_hz: float = 2000.0, block_samples: int = 128, emg_options: dict[str, Any] | None = None,
                  world: SimWorld | None = None) -> CursorSession:
    """A calibrated subject at the cursor with ``paradigm`` (``"four-target"`` or ``"scanning"``)."""
    world = world or SimWorld(seed=seed)
    emg = SimEMG(world=world, mode="bandpower", sample_rate_hz=sample_rate_hz, block_samples=block_samples,
                 mains_hz=mains_hz, seed=seed, **(emg_options or {}))
    emg.open()
    config = ChainConfig(sample_rate_hz=sample_rate_hz, mains_hz=mains_hz)
    gains = _calibrate(world, emg, config)
    four = FourTargetSelector()
    selector: Selector = four if paradigm == "four-target" else ScanningSelector()
    controller = CursorController(emg, gains, world.clock, config=config, selector=selector)
    user = SimulatedUser(emg, selector, world.rng(f"cursor-user/{seed}"), skill)
    session = CursorSession(world, emg, controller, user, gains, paradigm)
    for _ in session.run(6.0):  # settle at rest
        pass
    # the rest area goes where this subject's relaxed cursor sits (last 3 s)
    rest = frames_array(controller.frames)[-96:, 1:3].mean(axis=0)
    if isinstance(selector, FourTargetSelector):
        selector.layout = selector.layout.centred_at(float(rest[0]), float(rest[1]))
        selector.reset()
    elif isinstance(selector, ScanningSelector):
        selector.off_level += float(rest.sum())
        selector.on_level += float(rest.sum())
        selector.reset()
    user.rest_xy = (float(rest[0]), float(rest[1]))
    return session


# -- the target task -----------------------------------------------------------------------------
def run_targets(session: CursorSession, trials_per_target: int = 6, *, time_limit_s: float = 30.0) -> dict[str, Any]:
    """Cued trials: the user is cued a target (input) and selects it; per trial the time
    from the cue to the first activation and whether it was the cued one."""
    rng = session.world.rng(f"cursor-targets/{session.paradigm}")
    cues = rng.permutation(np.repeat(np.arange(1, 5), trials_per_target))
    per: dict[int, list[tuple[float, bool]]] = {k: [] for k in range(1, 5)}
    user = session.user
    timeouts_before = _count(session.selector, "timeout")
    for cue in cues:
        _back_to_rest(session)
        t_cue = session.now()
        user.aim(int(cue), t_cue, think=False)
        result: tuple[float, bool] | None = None
        while session.now() - t_cue < time_limit_s and result is None:
            for a in session.step():
                if a.first:
                    result = (a.t_s - t_cue, a.input == cue)
                    user.made_selection()
                    break
        per[int(cue)].append(result if result is not None else (math.inf, False))
        user.hold_continuous = False
        user.aim(None, session.now(), think=False)
    times = {k: [t for t, _ in v if math.isfinite(t)] for k, v in per.items()}
    return {
        "selection_time_s": {str(k): float(np.mean(times[k])) if times[k] else None for k in per},
        "accuracy": {str(k): float(np.mean([ok for _, ok in v])) for k, v in per.items()},
        "trials_per_target": trials_per_target,
        "timeouts": _count(session.selector, "timeout") - timeouts_before,
    }


def _back_to_rest(session: CursorSession, settle_s: float = 1.0) -> None:
    """Let the user return to rest and the selector become idle."""
    session.user.aim(None, session.now(), think=False)
    session.user.hold_continuous = False
    calm = 0.0
    limit = session.now() + 20.0
    while calm < settle_s and session.now() < limit:
        session.step()
        sel = session.selector
        idle = sel.state == "idle"
        x, y = session.controller.position
        at_rest = sel.layout.in_rest((x, y)) if isinstance(sel, FourTargetSelector) else (x + y < 0.3)
        calm = calm + session.emg.config.block_samples / session.emg.config.sample_rate_hz if (idle and at_rest) else 0.0


def _count(selector: Selector, kind: str) -> int:
    return sum(1 for e in selector.events if e.kind == kind)


# -- the grasp task ------------------------------------------------------------------------------------
@dataclass
class _Plan:
    rx_deg: float
    rz_deg: float


def _rotation_plan(pipeline: GraspPipeline, desired: np.ndarray, step: float = 5.0) -> _Plan:
    """The demonstration rotations (forward only, as inputs 3 / 4 turn one way) that bring
    the demonstration hand closest to ``desired`` with the least turning."""
    rx, rz = demonstration_rotation(pipeline.demo_base or (1.0, 0.0, 0.0), desired,
                                    current_rx_deg=pipeline.demo_rx_deg,
                                    current_rz_deg=pipeline.demo_rz_deg, step_deg=step)
    return _Plan(rx, rz)


def _acceptable(c: GraspCandidate | None, task: GraspTask, tolerance: float) -> bool:
    return c is not None and bool(c.reachable) and c.object == task.object \
        and angle_deg(c.palm_normal, task.desired) <= tolerance


def _decide(p: GraspPipeline, task: GraspTask, aligned: bool, plan: _Plan | None, reviewed: int,
            rate_deg_s: float, anticipation_s: float) -> tuple[int, bool]:
    """The input the user wants now, and whether a continuous input should keep going."""
    st = p.stage
    if st is Stage.INITIALIZATION:
        return (1 if (not p.recognized or aligned) else 2), False
    if st is Stage.OBJECT_SELECTION:
        return (2 if p.highlighted_object.name == task.object else 1), False
    if st is Stage.INITIAL_REVIEW:
        if p.highlighted_object.name != task.object:
            return BACK_INPUT, False
        tol = task.tolerance_deg if not task.refine else 90.0
        if reviewed > len(p.grasps):
            return 2, False  # nothing better in the list: take the top one and refine
        return (2 if _acceptable(p.current_grasp, task, tol) else 1), False
    if st is Stage.PLANNER_INITIALIZATION:
        if p.chosen is None or p.chosen.object != task.object:
            return BACK_INPUT, False
        if task.refine or not _acceptable(p.chosen, task, task.tolerance_deg):
            return 2, False
        return 1, False
    if st is Stage.REFINEMENT:
        near = angle_deg(p.demo_normal, task.desired) <= task.tolerance_deg * 0.6
        if near and not p.demo_flagged:
            return 2, False
        assert plan is not None
        lead = rate_deg_s * anticipation_s
        dx = (plan.rx_deg - p.demo_rx_deg) % 360
        dz = (plan.rz_deg - p.demo_rz_deg) % 360
        if 2.5 < dx < 357.5:
            return 3, dx > lead
        if 2.5 < dz < 357.5:
            return 4, dz > lead
        return 2, False
    if st is Stage.FINAL_REVIEW:
        if reviewed > len(p.grasps):
            return BACK_INPUT, False
        return (2 if _acceptable(p.current_grasp, task, task.tolerance_deg) else 1), False
    if st is Stage.CONFIRMATION:
        return (2 if _acceptable(p.chosen, task, task.tolerance_deg) else 1), False
    return 2, False


def run_grasp(session: CursorSession, task: GraspTask, *, hand: Any | None = None, scene: TableScene | None = None,
              recognition_s: float = 60.0, misalign_p: float = 0.15, time_limit_s: float = 2400.0) -> dict[str, Any]:
    """One attempt through the seven stages; the confirmed grip then runs on ``hand``."""
    rng = session.world.rng(f"cursor-grasp/{task.label}/{session.now():.3f}")
    state = {"aligned": True}

    def recognize() -> TableScene:
        state["aligned"] = bool(rng.random() >= misalign_p)
        return scene or default_scene()

    pipe = GraspPipeline(scene or default_scene(), recognize=recognize, recognition_s=recognition_s)
    user = session.user
    sel = session.selector
    t0 = session.now()
    counts_before = {k: _count(sel, k) for k in ("timeout",)}
    inputs = mistakes = 0
    plan: _Plan | None = None
    reviewed = 0
    stage_seen = (pipe.stage, pipe.grasp_index, pipe.object_index, pipe.recognized)
    want, keep = _decide(pipe, task, state["aligned"], plan, reviewed, pipe.rotate_deg_s, user.p.anticipation_s)
    user.aim(want, session.now())
    session.timeline.append((session.now(), pipe.stage.name))
    while pipe.stage is not Stage.EXECUTE and session.now() - t0 < time_limit_s:
        for a in session.step():
            if a.first:
                inputs += 1
                user.made_selection()
                if a.input != user.want:
                    mistakes += 1
            tr: Transition | None = pipe.handle(a)
            if tr is not None and tr.action in ("next_grasp",):
                reviewed += 1
        if pipe.busy(session.now()):
            user.aim(None, session.now(), think=False)
            continue
        now_seen = (pipe.stage, pipe.grasp_index, pipe.object_index, pipe.recognized)
        if now_seen[0] is not stage_seen[0]:
            session.timeline.append((session.now(), pipe.stage.name))
            reviewed = 0
            if pipe.stage is Stage.REFINEMENT:
                plan = _rotation_plan(pipe, task.desired)
        changed = now_seen != stage_seen
        stage_seen = now_seen
        want, keep = _decide(pipe, task, state["aligned"], plan, reviewed, pipe.rotate_deg_s, user.p.anticipation_s)
        user.hold_continuous = keep
        in_continuous = sel.state == "continuous" and sel.selected == want
        if not in_continuous:
            user.aim(want, session.now(), think=changed or user.want is None)
    elapsed = session.now() - t0
    result: dict[str, Any] = {
        "label": task.label, "object": task.object, "refined": task.refine,
        "time_s": round(elapsed, 3), "inputs": inputs,
        "timeouts": _count(sel, "timeout") - counts_before["timeout"], "mistaken_selections": mistakes,
        "stages_visited": [t.after.name.lower() for t in pipe.history if t.before is not t.after],
        "went_back": sum(1 for t in pipe.history if t.action in ("back", "back_to_refinement")),
    }
    chosen = pipe.chosen if pipe.stage is Stage.EXECUTE else None
    result["grasp"] = None if chosen is None else {
        "grip": chosen.grip, "source": chosen.source, "reachable": chosen.reachable,
        "angle_to_wanted_deg": round(angle_deg(chosen.palm_normal, task.desired), 3)}
    executed = False
    if chosen is not None and hand is not None:
        executed = _execute(hand, chosen, session.world)
    result["executed_on_hand"] = executed
    result["success"] = bool(chosen is not None and chosen.reachable and chosen.object == task.object
                             and (executed or hand is None))
    user.aim(None, session.now(), think=False)
    session.timeline.append((session.now(), "EXECUTE" if chosen else "GAVE_UP"))
    return result


def _execute(hand: Any, grasp: GraspCandidate, world: SimWorld) -> bool:
    """Pre-shape then close the chosen grip on ``hand`` (a velocity-mode Hand)."""
    from ...grips import GripExecutor, load_library

    grip = load_library()[grasp.grip]
    if not hand.is_enabled:
        hand.enable()
    ex = GripExecutor(hand, world.clock)
    ok = True
    for step in (grip.preshape, grip.close):
        if step.commands:
            report = ex.run(step)
            ok = ok and report.state.value == "done"
    return ok


def frames_array(frames: list[DisplayFrame]) -> np.ndarray:
    """(n, 5) t, x, y, p1, p2 of displayed frames (for plots)."""
    return np.array([[f.t_s, f.x, f.y, f.p1_v2, f.p2_v2] for f in frames]).reshape(-1, 5)
