"""The grounder's decisions, without ROS: cleaning expressions, choosing the next vantage, the debug image."""

from __future__ import annotations

import random
import re
import time
import unicodedata
from collections.abc import Callable
from dataclasses import dataclass, field
from enum import IntEnum
from typing import Protocol

import cv2
import numpy as np

from snare_ros.dataset.snare_format import NUM_VIEWS
from snare_ros.timing import Timings

VIEW_STEP_DEG = 360.0 / NUM_VIEWS
POLICIES = ("fixed", "random", "next-best-view")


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


def known_words(text: str, tokenizer) -> list[str]:
    """The words of text that the text encoder's tokenizer has as one vocabulary entry of two letters or more.

    A word the tokenizer must spell in pieces, or cannot spell at all, is one the encoder never learnt as a word;
    single characters are in its vocabulary as an alphabet, not as words ("42", a Chinese sentence have none).
    """
    unknown = {tokenizer.unk_token}
    return [word for word in re.findall(r"\w+", text)
            if sum(c.isalpha() for c in word) >= 2 and len(pieces := tokenizer.tokenize(word)) == 1
            and pieces[0] not in unknown]


def model_tokenizer(model):
    """The tokenizer of the model's text encoder: CLIP's own, else the sentence encoder's (MiniLM)."""
    tokenizer = getattr(model.encoder, "tokenizer", None)
    if tokenizer is None:
        from snare_ros.models.encoders import minilm

        tokenizer = minilm().tokenizer
    return tokenizer


def predicted_views(estimated: np.ndarray, seen_azimuth_deg: float, azimuth_deg: float) -> np.ndarray:
    """Views each candidate would show from a camera at azimuth_deg, given its view estimated at seen_azimuth_deg.

    SimSNARE's view i is the camera at azimuth i*45 degrees in the object's frame, so turning the camera
    by d degrees about the workspace advances every object's view by d/45.
    """
    return np.round(estimated + (azimuth_deg - seen_azimuth_deg) / VIEW_STEP_DEG).astype(int) % NUM_VIEWS


@dataclass(frozen=True)
class VantageChoice:
    name: str | None
    reason: str


def view_steps_apart(steps: int) -> float:
    """How far apart two views are, in 45 degree steps: the gain of a view when the model names none."""
    return float(min(steps % NUM_VIEWS, NUM_VIEWS - steps % NUM_VIEWS))


def choose_vantage(policy: str, options: dict[str, float], visited: list[str], current_azimuth_deg: float,
                   estimated_views: np.ndarray | None, confidence: float, stop_confidence: float,
                   rng: random.Random, fixed: str,
                   view_gain: Callable[[int], float] = view_steps_apart) -> VantageChoice:
    """The next vantage point (name) to look from, or None to answer now.

    options maps vantage names to their azimuths. fixed always takes `fixed`; random picks one not yet
    visited; next-best-view stops when the answer is already confident enough and otherwise takes the
    vantage with the most expected gain: for each candidate, the view it would show there is predicted
    from LaGOR's estimate of its current view (without estimates, from the turn alone), and
    view_gain(offset) scores that view against the nearest one seen; the shorter move wins ties.
    """
    if policy not in POLICIES:
        raise ValueError(f"view policy must be one of {POLICIES}, got {policy!r}")
    unvisited = {n: a for n, a in options.items() if n not in visited}
    if policy == "fixed":
        return VantageChoice(fixed if fixed not in visited else None, "fixed second vantage")
    if not unvisited:
        return VantageChoice(None, "every vantage point visited")
    if policy == "random":
        return VantageChoice(rng.choice(sorted(unvisited)), "random vantage")
    if confidence >= stop_confidence:
        return VantageChoice(None, f"confident enough after {len(visited)} view(s) ({confidence:.2f})")
    seen = np.asarray(estimated_views) if estimated_views is not None and (np.asarray(estimated_views) >= 0).all() \
        else np.zeros((1, 1), int)

    def score(item: tuple[str, float]) -> tuple[float, float]:
        turn = item[1] - current_azimuth_deg
        new = predicted_views(seen[:, -1], current_azimuth_deg, item[1])
        gains = [min(view_gain(int(v - s)) for s in row) for v, row in zip(new, seen, strict=True)]
        return float(np.mean(gains)), -abs((turn + 180.0) % 360.0 - 180.0)

    best = max(unvisited.items(), key=score)
    return VantageChoice(best[0], f"next-best-view (expected gain {score(best)[0]:.2f})")


def debug_image(rgb: np.ndarray, boxes: dict[int, tuple[int, int, int, int]], probabilities: dict[int, float],
                chosen: int | None, expression: str, status: str) -> np.ndarray:
    """The camera image with every candidate's box and probability, the chosen one in green, and the text."""
    out = np.ascontiguousarray(rgb.copy())
    for obj_id, (x, y, w, h) in boxes.items():
        colour = (0, 200, 0) if obj_id == chosen else (230, 160, 0)
        cv2.rectangle(out, (x, y), (x + w, y + h), colour, 3 if obj_id == chosen else 2)
        label = f"#{obj_id} p={probabilities.get(obj_id, float('nan')):.2f}"
        cv2.putText(out, label, (x, max(14, y - 6)), cv2.FONT_HERSHEY_SIMPLEX, 0.5, colour, 2, cv2.LINE_AA)
    banner = f"{expression[:70]}  [{status}]"
    cv2.rectangle(out, (0, 0), (out.shape[1], 24), (0, 0, 0), -1)
    cv2.putText(out, banner.encode("ascii", "replace").decode(), (6, 17), cv2.FONT_HERSHEY_SIMPLEX, 0.5,
                (255, 255, 255), 1, cv2.LINE_AA)
    return out


@dataclass(frozen=True)
class SeenObject:
    """One segmented object in one view: its stable id, masked square crop, world centroid and image box."""

    id: int
    crop: np.ndarray
    position: tuple[float, float, float]
    box: tuple[int, int, int, int]


# The stages a progress callback hears of (the words of snare_msgs/action/Ground's STAGE_* constants).
MOVING, LOOKING, DECIDING = "moving", "looking", "deciding"
Progress = Callable[[str, list[str]], None]


def no_progress(_stage: str, _vantages: list[str]) -> None:
    """The progress callback of a request nobody watches."""


class Robot(Protocol):
    """What the selector needs of a robot: the ROS node and the in-process benchmark both provide it."""

    def move(self, vantage: str) -> bool:
        """Bring the camera to vantage; False when the arm cannot."""

    def look(self) -> list[SeenObject]:
        """The objects of the first segmented view taken after the call; RequestError on a silent camera."""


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
    """Per candidate id: its crops' features, one per view that showed it, and its latest world position."""

    features: dict[int, list[np.ndarray]] = field(default_factory=dict)
    positions: dict[int, tuple[float, float, float]] = field(default_factory=dict)


@dataclass(frozen=True)
class SelectorConfig:
    num_views: int = 2
    policy: str = "fixed"
    initial_vantage: str = "initial"
    fixed_vantage: str = "left_high"
    second_vantages: tuple[str, ...] = ("left_high", "right_high")
    # Azimuths (degrees) of the vantage points, for next-best-view's predictions; unknown ones count as 0.
    azimuths: dict[str, float] = field(default_factory=dict)
    confidence_threshold: float = 0.6
    stop_confidence: float = 0.9
    max_expression_chars: int = 1000

    def __post_init__(self) -> None:
        if self.policy not in POLICIES:
            raise ValueError(f"view_policy must be one of {', '.join(POLICIES)}, got {self.policy!r}")


class ReferentSelector:
    """The grounder's procedure: look, decide, look again from a chosen vantage, decide, report."""

    def __init__(self, model, config: SelectorConfig, seed: int = 0) -> None:
        self.model, self.config, self.rng = model, config, random.Random(seed)
        self.options = {n: config.azimuths.get(n, 0.0) for n in config.second_vantages}
        self.tokenizer = model_tokenizer(model)
        self.progress: Progress = no_progress

    def answer(self, expression: str, robot: Robot, progress: Progress | None = None) -> Answer:
        """Exactly one Answer for every expression, whatever goes wrong.

        progress(stage, vantages so far) hears of each stage before it starts; a RequestError it raises (a
        cancelled goal, a node shutting down) ends the request with that status.
        """
        answer = Answer(expression=expression[:self.config.max_expression_chars])
        self.progress = progress or no_progress
        try:
            self._answer(answer, robot, expression)
        except RequestError as failure:
            answer.status, answer.message = failure.status, str(failure)
        except Exception as err:  # every request must get its answer
            answer.status, answer.message = Status.ERROR, f"internal error: {err!r}"
        return answer

    def _answer(self, answer: Answer, robot: Robot, expression: str) -> None:
        try:
            answer.expression = clean_expression(answer.expression, self.config.max_expression_chars)
        except ExpressionError as err:
            raise RequestError(Status.BAD_EXPRESSION, str(err)) from err
        notes = [note for note in [cut_note(expression, self.config.max_expression_chars)] if note]
        words = known_words(answer.expression, self.tokenizer)
        if not self._move(robot, self.config.initial_vantage, answer):
            notes.append(f"could not go to {self.config.initial_vantage}: first look from where the camera is")
        seen = Observations()
        self._look(robot, answer, seen, self.config.initial_vantage)
        features = seen.features
        if not features:
            raise RequestError(Status.NO_OBJECTS, "no object is visible on the table")
        if len(features) == 1:
            self._choose(answer, seen, np.ones(1), np.full((1, 1), -1))
            raise RequestError(Status.SINGLE_OBJECT,
                               f"only object {answer.candidate_ids[0]} is visible: nothing to choose between")
        self.progress(DECIDING, answer.vantages)
        text = self._timed(answer, "encoding", lambda: self.model.encode_text([answer.expression])[0])
        decision = self._timed(answer, "head", lambda: self.model.decide(text, stack_views(features)))
        refused: list[str] = []
        while len(answer.vantages) < self.config.num_views:
            here = self.config.azimuths.get(answer.vantages[-1], 0.0)
            choice = choose_vantage(self.config.policy, self.options, answer.vantages + refused,
                                    here, decision.estimated_views, decision.confidence,
                                    self.config.stop_confidence, self.rng, self.config.fixed_vantage,
                                    getattr(self.model, "view_gain", view_steps_apart))
            if choice.name is None:
                notes.append(choice.reason)
                break
            if not self._move(robot, choice.name, answer):
                refused.append(choice.name)
                answer.status = Status.VANTAGE_UNREACHABLE
                notes.append(f"vantage {choice.name} unreachable: answered from {len(answer.vantages)} view(s)")
                if self.config.policy == "fixed" or len(refused) >= 2:
                    break
                continue
            self._look(robot, answer, seen, choice.name)
            self.progress(DECIDING, answer.vantages)
            decision = self._timed(answer, "head", lambda: self.model.decide(text, stack_views(features)))
        self._choose(answer, seen, decision.probabilities, decision.estimated_views)
        if answer.status == Status.OK and decision.confidence < self.config.confidence_threshold:
            answer.status = Status.UNSURE
        if not words:
            answer.status = Status.UNSURE if answer.status == Status.OK else answer.status
            notes.append("no word of the expression is one the model's text encoder knows")
        answer.message = "; ".join([f"object {answer.chosen_id} with p={decision.confidence:.2f}"] + notes)

    def _move(self, robot: Robot, vantage: str, answer: Answer) -> bool:
        self.progress(MOVING, answer.vantages)
        tick = time.monotonic()
        try:
            return robot.move(vantage)
        finally:
            answer.motion_time += time.monotonic() - tick

    def _look(self, robot: Robot, answer: Answer, seen: Observations, vantage: str) -> None:
        """Add a view's crops of the candidates (every object, on the first look) to seen."""
        self.progress(LOOKING, answer.vantages)
        tick = time.monotonic()
        view = robot.look()
        answer.perception_time += time.monotonic() - tick
        present = [o for o in view if not answer.vantages or o.id in seen.features]
        if present:
            crops = self._timed(answer, "encoding", lambda: self.model.encode_images([o.crop for o in present]))
            for obj, feature in zip(present, crops, strict=True):
                seen.features.setdefault(obj.id, []).append(feature)
                seen.positions[obj.id] = obj.position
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


def stack_views(features: dict[int, list[np.ndarray]]) -> np.ndarray:
    """[M, N, D]: every candidate's views, its last one repeated where a later view missed it."""
    n = max(len(f) for f in features.values())
    return np.stack([np.stack(f + [f[-1]] * (n - len(f))) for f in features.values()])
