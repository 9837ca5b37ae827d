"""The seven-stage grasp pipeline of seed 002 (Sec. V-A), driven by four inputs.

========================  ==================================  ==================================
stage                     input 1 ("no" / next)               input 2 ("yes" / proceed)
========================  ==================================  ==================================
1 initialization          run recognition; then accept it     re-run recognition
2 object selection        highlight the next object           select the highlighted object
3 initial review          next pre-planned grasp              select it
4 planner initialization  accept it: go to 7 (confirmation)   refine it: go to 5
5 refinement              back to 4                           stop the planner: go to 6
6 final review            next grasp of the re-ranked list    select it: go to 7
7 confirmation            back to 5 (refinement)              execute the grasp
========================  ==================================  ==================================

In refinement, inputs 3 and 4 (continuous) rotate the demonstration hand about the
object's x and z axes at ``rotate_deg_s``; the on-line planner adds grasps at the
demonstrated approach, the list is re-ranked by closeness to it (unreachable grasps
last), and the five-nearest-neighbour vote flags an unreachable demonstration.

Going back is always possible, as the seed requires: outside refinement input 3 (its
first activation) returns to the previous stage (the seed leaves inputs 3 and 4 unused
there), in refinement input 1 does, and confirmation's input 1 is the seed's own way
back. Lists wrap, so a mistaken "next" is undone by cycling on.
"""

from __future__ import annotations

import enum
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from .grasps import (
    CandidateSource,
    GraspCandidate,
    GripDatabase,
    SceneObject,
    TableScene,
    _angle_of_units,
    _unit,
    angle_deg,
    check_reachability,
    demonstration_unreachable,
    rotate_about_object,
)
from .selectors import Activation

__all__ = ["Stage", "Transition", "GraspPipeline", "BACK_INPUT"]

#: the input that goes back a stage outside refinement
BACK_INPUT = 3


class Stage(enum.IntEnum):
    INITIALIZATION = 1
    OBJECT_SELECTION = 2
    INITIAL_REVIEW = 3
    PLANNER_INITIALIZATION = 4
    REFINEMENT = 5
    FINAL_REVIEW = 6
    CONFIRMATION = 7
    EXECUTE = 8  # confirmed: the grasp goes to the hand


@dataclass(frozen=True)
class Transition:
    """One handled input: :ivar t_s: when. :ivar input: which. :ivar before, after: stages.
    :ivar action: what it did (``"next_object"``, ``"back"``, ``"rotate_x"``...)."""

    t_s: float
    input: int
    before: Stage
    after: Stage
    action: str


@dataclass
class GraspPipeline:
    """State machine of the pipeline.

    :ivar scene: the table scene (objects and clearance checks).
    :ivar source: pre-planned database and on-line planner (default: the grip library).
    :ivar recognize: object recognition, called on input 1 in stage 1; returns the scene
        seen (default: the scene as given). :ivar recognition_s: how long it runs, s
        (inputs meanwhile are ignored; the seed's took about 60 s).
    :ivar rotate_deg_s: demonstration hand rotation speed while input 3 / 4 is held.
    :ivar plan_step_deg: the on-line planner runs again once the demonstration has turned
        this far since its last run.
    """

    scene: TableScene
    source: CandidateSource = field(default_factory=GripDatabase)
    recognize: Callable[[], TableScene] | None = None
    recognition_s: float = 0.0
    rotate_deg_s: float = 20.0
    plan_step_deg: float = 5.0

    def __post_init__(self) -> None:
        self.reset()

    def reset(self) -> None:
        self.stage = Stage.INITIALIZATION
        self.recognized = False
        self.busy_until_s = -np.inf
        self.object_index = 0
        self.grasps: list[GraspCandidate] = []
        self.grasp_index = 0
        self.chosen: GraspCandidate | None = None
        self.demo_rx_deg = 0.0
        self.demo_rz_deg = 0.0
        self.demo_base: tuple[float, float, float] | None = None
        self.demo_flagged = False
        self.history: list[Transition] = []
        self._came_to_confirmation_from = Stage.PLANNER_INITIALIZATION
        self._planned_at: np.ndarray | None = None

    # -- views -----------------------------------------------------------------------------
    @property
    def objects(self) -> tuple[SceneObject, ...]:
        return self.scene.objects

    @property
    def highlighted_object(self) -> SceneObject:
        return self.scene.objects[self.object_index % len(self.scene.objects)]

    @property
    def current_grasp(self) -> GraspCandidate | None:
        return self.grasps[self.grasp_index % len(self.grasps)] if self.grasps else None

    @property
    def demo_normal(self) -> np.ndarray:
        """The demonstration hand's approach direction (palm normal)."""
        base = self.demo_base if self.demo_base is not None else (1.0, 0.0, 0.0)
        return rotate_about_object(base, self.demo_rx_deg, self.demo_rz_deg)

    def busy(self, t_s: float) -> bool:
        return t_s < self.busy_until_s

    # -- inputs ------------------------------------------------------------------------------
    def handle(self, a: Activation) -> Transition | None:
        """Apply one activation; returns the transition made (``None``: ignored)."""
        if self.stage is Stage.EXECUTE or self.busy(a.t_s):
            return None
        before = self.stage
        action: str | None
        if a.input in (3, 4) and self.stage is Stage.REFINEMENT:
            action = self._rotate(a)
        elif not a.first:
            return None  # a held input outside refinement acts once, at its first activation
        elif a.input == BACK_INPUT and self.stage is not Stage.REFINEMENT:
            action = self._back(a.t_s)
        elif a.input == 4:
            action = "ignored"
        else:
            action = self._forward(a.input, a.t_s)
        if action is None:
            return None
        tr = Transition(a.t_s, a.input, before, self.stage, action)
        if a.first or action not in ("rotate_x", "rotate_z"):
            self.history.append(tr)
        return tr

    def _forward(self, inp: int, t_s: float) -> str:
        st = self.stage
        yes = inp == 2
        if st is Stage.INITIALIZATION:
            if not self.recognized or yes:
                self._run_recognition(t_s)
                return "recognize"
            self.stage, self.object_index = Stage.OBJECT_SELECTION, 0
            return "accept_recognition"
        if st is Stage.OBJECT_SELECTION:
            if not yes:
                self.object_index = (self.object_index + 1) % len(self.scene.objects)
                return "next_object"
            obj = self.highlighted_object
            self.grasps = self._ranked(check_reachability(self.scene, self.source.database(obj)), None)
            self.grasp_index = 0
            self.stage = Stage.INITIAL_REVIEW
            return "select_object"
        if st is Stage.INITIAL_REVIEW:
            if not yes:
                self.grasp_index = (self.grasp_index + 1) % max(1, len(self.grasps))
                return "next_grasp"
            self.chosen = self.current_grasp
            self.stage = Stage.PLANNER_INITIALIZATION
            return "select_grasp"
        if st is Stage.PLANNER_INITIALIZATION:
            if not yes:
                self._came_to_confirmation_from = Stage.PLANNER_INITIALIZATION
                self.stage = Stage.CONFIRMATION
                return "accept_grasp"
            self._start_refinement()
            return "refine"
        if st is Stage.REFINEMENT:
            if not yes:
                self.stage = Stage.PLANNER_INITIALIZATION
                return "back"
            self.grasps = self._ranked(self.grasps, self.demo_normal)
            self.grasp_index = 0
            self.stage = Stage.FINAL_REVIEW
            return "stop_planner"
        if st is Stage.FINAL_REVIEW:
            if not yes:
                self.grasp_index = (self.grasp_index + 1) % max(1, len(self.grasps))
                return "next_grasp"
            self.chosen = self.current_grasp
            self._came_to_confirmation_from = Stage.FINAL_REVIEW
            self.stage = Stage.CONFIRMATION
            return "select_grasp"
        # confirmation
        if not yes:
            self._start_refinement(keep_demo=True)
            return "back_to_refinement"
        self.stage = Stage.EXECUTE
        return "execute"

    def _back(self, t_s: float) -> str | None:
        st = self.stage
        if st is Stage.INITIALIZATION:
            return None  # nothing before the first stage (re-run recognition with input 2)
        if st is Stage.CONFIRMATION:
            self.stage = self._came_to_confirmation_from
        elif st is Stage.FINAL_REVIEW:
            self.stage = Stage.REFINEMENT
        elif st is Stage.OBJECT_SELECTION:
            self.stage, self.recognized = Stage.INITIALIZATION, True
        else:
            self.stage = Stage(int(st) - 1)
        return "back"

    def _rotate(self, a: Activation) -> str:
        step = self.rotate_deg_s * a.dt_s
        if a.input == 3:
            self.demo_rx_deg = (self.demo_rx_deg + step) % 360.0
        else:
            self.demo_rz_deg = (self.demo_rz_deg + step) % 360.0
        if self._planned_at is None or angle_deg(self._planned_at, self.demo_normal) >= self.plan_step_deg:
            self._replan()
        return "rotate_x" if a.input == 3 else "rotate_z"

    # -- planning ----------------------------------------------------------------------------
    def _run_recognition(self, t_s: float) -> None:
        if self.recognize is not None:
            self.scene = self.recognize()
        self.recognized = True
        self.busy_until_s = t_s + self.recognition_s

    def _start_refinement(self, keep_demo: bool = False) -> None:
        grasp = self.chosen or self.current_grasp
        if not keep_demo or self.demo_base is None:
            self.demo_base = grasp.palm_normal if grasp is not None else (1.0, 0.0, 0.0)
            self.demo_rx_deg = self.demo_rz_deg = 0.0
        self.stage = Stage.REFINEMENT
        self._replan()

    def _replan(self) -> None:
        """The on-line planner: grasps at the demonstrated approach join the list, which is
        re-ranked; the vote decides whether the demonstration hand turns red."""
        obj = self.highlighted_object
        demo = self.demo_normal
        self._planned_at = demo
        new = check_reachability(self.scene, self.source.plan_near(obj, demo))
        known = {(c.grip, c.palm_normal) for c in self.grasps}
        self.grasps = self._ranked(self.grasps + [c for c in new if (c.grip, c.palm_normal) not in known], demo)
        self.grasp_index = 0
        self.demo_flagged = demonstration_unreachable(demo, self.grasps)

    @staticmethod
    def _ranked(cands: list[GraspCandidate], demo: np.ndarray | None) -> list[GraspCandidate]:
        """Reachable first; among them by angle to the demonstration (when there is one),
        then quality; unreachable ones at the end, in the same order."""
        ud = _unit(demo) if demo is not None else None  # once, not once per candidate: same bits

        def key(c: GraspCandidate) -> tuple[int, float, float]:
            ang = _angle_of_units(_unit(c.palm_normal), ud) if ud is not None else 0.0
            return (0 if c.reachable else 1, round(ang, 6), -c.quality)
        return sorted(cands, key=key)
