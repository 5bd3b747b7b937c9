"""The grounder's procedure without ROS: clean the expression, look, decide, look again, report.

ReferentSelector runs it over any Robot (snare_ros.robots) with any Model that has the interface below
(snare_ros.models.GroundingModel does); view policies are in snare_ros.policies.
"""

from __future__ import annotations

import dataclasses
import random
import re
import time
import unicodedata
from collections.abc import Callable
from dataclasses import dataclass, field
from enum import IntEnum
from typing import Protocol

import numpy as np

from snare_ros.metric_size import SizeClaim, size_claims, size_probabilities
from snare_ros.parameters import described
from snare_ros.policies import POLICIES, FixedPolicy, NextBestView, RandomPolicy, Situation, VantageChoice, ViewPolicy
from snare_ros.robots import Robot, SeenObject
from snare_ros.timing import Timings

SECOND_VANTAGES = ("left_high", "right_high", "left", "right", "far_left", "far_right")


class Status(IntEnum):
    """The outcome of one request; the same numbers as snare_msgs/GroundingResult's STATUS_* constants."""

    OK = 0
    UNSURE = 1
    BAD_EXPRESSION = 2
    NO_OBJECTS = 3
    SINGLE_OBJECT = 4
    VANTAGE_UNREACHABLE = 5
    CAMERA_TIMEOUT = 6
    ERROR = 7
    CANCELED = 8
    SHUTDOWN = 9


class RequestError(Exception):
    """A request ends early with this status and message."""

    def __init__(self, status: Status, message: str) -> None:
        super().__init__(message)
        self.status = status


class ExpressionError(ValueError):
    """An expression with nothing to ground."""


def clean_expression(text: str, max_chars: int) -> str:
    """Printable text with single spaces, cut to max_chars; ExpressionError when nothing is left.

    Control and format characters (including zero-width ones) are dropped; emoji and other scripts stay,
    the text encoder decides what they mean.
    """
    kept = "".join(" " if unicodedata.category(c) in ("Cc", "Zl", "Zp") or c.isspace() else c
                   for c in text if unicodedata.category(c) not in ("Cf", "Co", "Cs", "Cn"))
    cleaned = " ".join(kept.split())[:max_chars].strip()
    if not any(c.isalnum() for c in cleaned):
        raise ExpressionError("the expression is empty or has no letters or digits" if not cleaned
                              else f"the expression {cleaned[:40]!r} has no letters or digits")
    return cleaned


def cut_note(text: str, max_chars: int) -> str | None:
    """What the answer says when max_chars cut the cleaned expression (None when it was not cut)."""
    length = len(" ".join(text.split()))
    return f"the expression was cut to its first {max_chars} of {length} characters" if length > max_chars else None


class Tokenizer(Protocol):
    unk_token: str

    def tokenize(self, text: str) -> list[str]:
        """The vocabulary entries that spell text."""


class Decision(Protocol):
    probabilities: np.ndarray  # [M], over the candidates
    estimated_views: np.ndarray  # [M, N]: each candidate's view (0..7) in each look, -1 without an estimator

    @property
    def confidence(self) -> float:
        """The chosen candidate's probability."""


class Model(Protocol):
    """What the selector needs of a grounding model (snare_ros.models.GroundingModel is one)."""

    @property
    def tokenizer(self) -> Tokenizer:
        """The text encoder's tokenizer: which words the model can read."""

    def encode_text(self, texts: list[str]) -> np.ndarray:
        """[T, D] text features."""

    def encode_images(self, crops: list[np.ndarray]) -> np.ndarray:
        """[K, D] features of square crops."""

    def decide(self, text_feature: np.ndarray, image_features: np.ndarray) -> Decision:
        """Probabilities over M candidates from text [D] and their views [M, N, D]."""

    def view_gain(self, steps: int) -> float:
        """What a second view `steps` x 45 degrees from the first adds (next-best-view ranks vantages by it)."""


def known_words(text: str, tokenizer: Tokenizer) -> list[str]:
    """The words of text that the text encoder's tokenizer has as one vocabulary entry of two letters or more.

    A word the tokenizer must spell in pieces, or cannot spell at all, is one the encoder never learnt as a word;
    single characters are in its vocabulary as an alphabet, not as words ("42", a Chinese sentence have none).
    """
    unknown = {tokenizer.unk_token}
    return [word for word in re.findall(r"\w+", text)
            if sum(c.isalpha() for c in word) >= 2 and len(pieces := tokenizer.tokenize(word)) == 1
            and pieces[0] not in unknown]


# The stages a progress callback hears of (the words of snare_msgs/action/Ground's STAGE_* constants).
MOVING, LOOKING, DECIDING = "moving", "looking", "deciding"
Progress = Callable[[str, list[str]], None]


def no_progress(_stage: str, _vantages: list[str]) -> None:
    """The progress callback of a request nobody watches."""


@dataclass
class Answer:
    """Everything the grounder reports about one request."""

    expression: str
    status: Status = Status.OK
    message: str = ""
    chosen_id: int = 0
    chosen_position: tuple[float, float, float] = (0.0, 0.0, 0.0)
    candidate_ids: list[int] = field(default_factory=list)
    probabilities: list[float] = field(default_factory=list)
    estimated_views: list[int] = field(default_factory=list)
    vantages: list[str] = field(default_factory=list)
    last_view: list[SeenObject] = field(default_factory=list)
    perception_time: float = 0.0
    motion_time: float = 0.0
    model_time: float = 0.0
    timings: Timings = field(default_factory=Timings)  # the model's share: encoding and head


@dataclass
class Observations:
    """Per candidate id: its crops' features, one per view that showed it, its latest world position and its
    measured size, the largest of each extent over the views (each view measures only the sides it sees)."""

    features: dict[int, list[np.ndarray]] = field(default_factory=dict)
    positions: dict[int, tuple[float, float, float]] = field(default_factory=dict)
    sizes: dict[int, np.ndarray] = field(default_factory=dict)

    def add(self, obj: SeenObject, feature: np.ndarray) -> None:
        self.features.setdefault(obj.id, []).append(feature)
        self.positions[obj.id] = obj.position
        if obj.size is not None:
            size = np.asarray(obj.size, float)
            self.sizes[obj.id] = np.fmax(self.sizes.get(obj.id, size), size)


@dataclass
class Run:
    """One request under way: the robot, the answer so far, the arm's vantage table, who hears of its stages,
    what it has seen and the notes for its message."""

    robot: Robot
    answer: Answer
    table: dict[str, float]
    progress: Progress
    seen: Observations = field(default_factory=Observations)
    notes: list[str] = field(default_factory=list)
    size_claims: list[SizeClaim] = field(default_factory=list)  # read from measured sizes as well
    sizes_used: bool = False  # the last decision took the measured sizes into account


@dataclass(frozen=True)
class SelectorConfig:
    """How the grounder answers: the grounder node's run-time parameters (a goal may bring its own num_views and
    view_policy)."""

    num_views: int = described(2, "Most views of the candidates per answer (1: the paper's one-view baselines)",
                               1, 8, runtime=True)
    policy: str = described("fixed", "How the next vantage is chosen: fixed (fixed_vantage), random (one of "
                            "second_vantages) or next-best-view", runtime=True, name="view_policy")
    initial_vantage: str = described("initial", "Vantage of the first look", runtime=True)
    fixed_vantage: str = described("left_high", "The fixed policy's second vantage", runtime=True)
    second_vantages: tuple[str, ...] = described(SECOND_VANTAGES, "Vantages the random and next-best-view "
                                                 "policies choose from", runtime=True)
    confidence_threshold: float = described(0.6, "Below this probability the answer is UNSURE", 0.0, 1.0,
                                            runtime=True)
    stop_confidence: float = described(0.9, "next-best-view answers without moving once this confident", 0.0, 1.0,
                                       runtime=True)
    max_expression_chars: int = described(1000, "Longer expressions are cut (the answer says so)", 1, 100000,
                                          runtime=True)
    metric_size: bool = described(True, "Read whole-object size words (taller, smaller, narrower) from the "
                                  "segmenter's measured sizes too, not only from the views", runtime=True)

    def __post_init__(self) -> None:
        if self.policy not in POLICIES:
            raise ValueError(f"view_policy must be one of {', '.join(POLICIES)}, got {self.policy!r}")


def view_policy(config: SelectorConfig, rng: random.Random, view_gain: Callable[[int], float]) -> ViewPolicy:
    """The policy config.policy names."""
    if config.policy == "fixed":
        return FixedPolicy(config.fixed_vantage)
    if config.policy == "random":
        return RandomPolicy(rng)
    return NextBestView(config.stop_confidence, view_gain)


class ReferentSelector:
    """The grounder's procedure: look, decide, look again from a chosen vantage, decide, report."""

    def __init__(self, model: Model, config: SelectorConfig, seed: int = 0) -> None:
        self.model, self.config = model, config
        self.policy = view_policy(config, random.Random(seed), model.view_gain)

    def answer(self, expression: str, robot: Robot, progress: Progress | None = None) -> Answer:
        """Exactly one Answer for every expression, whatever goes wrong.

        progress(stage, vantages so far) hears of each stage before it starts; a RequestError it raises (a
        cancelled goal, a node shutting down) ends the request with that status.
        """
        answer = Answer(expression=expression[:self.config.max_expression_chars])
        try:
            self._answer(answer, robot, expression, progress or no_progress)
        except RequestError as failure:
            answer.status, answer.message = failure.status, str(failure)
        except Exception as err:  # every request must get its answer
            answer.status, answer.message = Status.ERROR, f"internal error: {err!r}"
        return answer

    def _answer(self, answer: Answer, robot: Robot, expression: str, progress: Progress) -> None:
        try:
            answer.expression = clean_expression(answer.expression, self.config.max_expression_chars)
        except ExpressionError as err:
            raise RequestError(Status.BAD_EXPRESSION, str(err)) from err
        run = Run(robot, answer, robot.vantages(), progress)
        run.notes += [note for note in [cut_note(expression, self.config.max_expression_chars)] if note]
        words = known_words(answer.expression, self.model.tokenizer)
        run.size_claims = size_claims(answer.expression) if self.config.metric_size else []
        initial = self.config.initial_vantage
        refusal = self._move(run, initial)
        if refusal:
            run.notes.append(f"could not go to {initial} ({refusal}): first look from where the camera is")
        planned = self._choice_before_deciding(run, initial)
        self._look(run, initial, planned.name if planned is not None and self._known(run, planned.name) else None)
        features = run.seen.features
        if not features:
            raise RequestError(Status.NO_OBJECTS, "no object is visible on the table")
        if len(features) == 1:
            self._choose(answer, run.seen, np.ones(1), np.full((1, 1), -1))
            raise RequestError(Status.SINGLE_OBJECT,
                               f"only object {answer.candidate_ids[0]} is visible: nothing to choose between")
        run.progress(DECIDING, answer.vantages)
        text = self._timed(answer, "encoding", lambda: self.model.encode_text([answer.expression])[0])
        decision = self._look_again(run, text, self._decide(run, text), planned)
        self._choose(answer, run.seen, decision.probabilities, decision.estimated_views)
        if answer.status == Status.OK and decision.confidence < self.config.confidence_threshold:
            answer.status = Status.UNSURE
        if not words:
            answer.status = Status.UNSURE if answer.status == Status.OK else answer.status
            run.notes.append("no word of the expression is one the model's text encoder knows")
        if run.sizes_used:
            run.notes.append(f"{', '.join(c.word for c in run.size_claims)}: measured sizes taken into account")
        answer.message = "; ".join([f"object {answer.chosen_id} with p={decision.confidence:.2f}"] + run.notes)

    def _choice_before_deciding(self, run: Run, first: str) -> VantageChoice | None:
        """The second vantage, chosen before the first look where the policy does not read its decision: the
        camera can then set off while that look is segmented."""
        if self.config.num_views < 2 or self.policy.reads_decision:
            return None
        return self.policy.choose(self._situation(run, [first], [], None))

    def _situation(self, run: Run, seen: list[str], refused: list[str], decision: Decision | None) -> Situation:
        """What the policy knows, the camera at seen[-1] (no estimates nor confidence before a decision)."""
        options = {name: run.table.get(name, 0.0) for name in self.config.second_vantages}
        estimated, confidence = ((decision.estimated_views, decision.confidence) if decision is not None
                                 else (np.full((0, 0), -1), float("nan")))
        return Situation(options, (*seen, *refused), run.table.get(seen[-1], 0.0), estimated, confidence)

    def _look_again(self, run: Run, text: np.ndarray, decision: Decision, planned: VantageChoice | None) -> Decision:
        """More views from the policy's vantages until num_views, the policy stops or two are refused (the fixed
        policy: one); the last decision. planned: the policy's first choice, made before the first look."""
        refused: list[str] = []
        answer = run.answer
        while len(answer.vantages) < self.config.num_views:
            choice = planned if planned is not None else self.policy.choose(
                self._situation(run, answer.vantages, refused, decision))
            planned = None
            if choice.name is None:
                run.notes.append(choice.reason)
                break
            refusal = self._move(run, choice.name)
            if refusal:
                refused.append(choice.name)
                answer.status = Status.VANTAGE_UNREACHABLE
                run.notes.append(f"vantage {choice.name} unreachable ({refusal}): answered from "
                                 f"{len(answer.vantages)} view(s)")
                if self.config.policy == "fixed" or len(refused) >= 2:
                    break
                continue
            self._look(run, choice.name)
            run.progress(DECIDING, answer.vantages)
            decision = self._decide(run, text)
        return decision

    def _decide(self, run: Run, text: np.ndarray) -> Decision:
        decision = self._timed(run.answer, "head", lambda: self.model.decide(text, stack_views(run.seen.features)))
        measured = measured_size_probabilities(run)
        run.sizes_used = measured is not None
        if measured is None:
            return decision
        combined = decision.probabilities * measured  # two independent experts: the views and the depth
        return dataclasses.replace(decision, probabilities=combined / combined.sum())

    @staticmethod
    def _known(run: Run, vantage: str) -> bool:
        """Whether the arm has the vantage (every name is, before the arm has said which it has)."""
        return not run.table or vantage in run.table

    def _move(self, run: Run, vantage: str) -> str | None:
        """Why the camera could not go to vantage (None when it got there)."""
        if not self._known(run, vantage):
            return f"the arm has no vantage point of that name; it has {', '.join(run.table)}"
        run.progress(MOVING, run.answer.vantages)
        tick = time.monotonic()
        try:
            return None if run.robot.move(vantage) else "the arm could not reach it"
        finally:
            run.answer.motion_time += time.monotonic() - tick

    def _look(self, run: Run, vantage: str, leave_for: str | None = None) -> None:
        """Add a view's crops of the candidates (every object, on the first look) to what the run has seen."""
        answer, seen = run.answer, run.seen
        run.progress(LOOKING, answer.vantages)
        tick = time.monotonic()
        view = run.robot.look(leave_for)
        answer.perception_time += time.monotonic() - tick
        present = [o for o in view if not answer.vantages or o.id in seen.features]
        if present:
            crops = self._timed(answer, "encoding", lambda: self.model.encode_images([o.crop for o in present]))
            for obj, feature in zip(present, crops, strict=True):
                seen.add(obj, feature)
        answer.candidate_ids = list(seen.features)
        answer.vantages.append(vantage)
        answer.last_view = view

    def _choose(self, answer: Answer, seen: Observations, probabilities: np.ndarray, views: np.ndarray) -> None:
        answer.chosen_id = answer.candidate_ids[int(np.argmax(probabilities))]
        answer.chosen_position = tuple(float(v) for v in seen.positions[answer.chosen_id])
        answer.probabilities = [float(p) for p in probabilities]
        answer.estimated_views = [int(v) for v in np.asarray(views).flatten()]

    def _timed(self, answer: Answer, stage: str, work):
        tick = time.monotonic()
        try:
            return work()
        finally:
            elapsed = time.monotonic() - tick
            answer.model_time += elapsed
            setattr(answer.timings, stage, getattr(answer.timings, stage) + elapsed)


def measured_size_probabilities(run: Run) -> np.ndarray | None:
    """What the candidates' measured sizes say of the expression's size words; None without both."""
    sizes = [run.seen.sizes.get(i) for i in run.seen.features]
    return None if any(s is None for s in sizes) else size_probabilities(run.size_claims, np.stack(sizes))


def stack_views(features: dict[int, list[np.ndarray]]) -> np.ndarray:
    """[M, N, D]: every candidate's views, its last one repeated where a later view missed it."""
    n = max(len(f) for f in features.values())
    return np.stack([np.stack(f + [f[-1]] * (n - len(f))) for f in features.values()])
