"""ReferentSelector: every branch against a fake robot and a fake model (fast), then the real simulator, segmenter
and shipped model in one process."""

from dataclasses import dataclass, field

import numpy as np
import pytest

from snare_ros.models.grounding import Decision
from snare_ros.referent import DECIDING, LOOKING, MOVING, ReferentSelector, RequestError, SelectorConfig, Status
from snare_ros.robots import SeenObject

TABLE = {"initial": 180.0, "left_high": 100.0, "right_high": -100.0, "left": 120.0, "right": -120.0,
         "far_left": 150.0, "far_right": -150.0, "top": 180.0}


class FakeTokenizer:
    """Knows a few whole words; spells anything else letter by letter."""

    unk_token = "[UNK]"
    words = {"the", "red", "blue", "box", "can", "mug"}

    def tokenize(self, text: str) -> list[str]:
        return [text.lower()] if text.lower() in self.words else list(text)


@dataclass
class FakeModel:
    """A crop's feature is its object's id; decide() gives each id the weight in `scores` (default 1)."""

    scores: dict[int, float] = field(default_factory=lambda: {1: 4.0, 2: 1.0})
    gain: dict[int, float] = field(default_factory=dict)
    tokenizer: FakeTokenizer = field(default_factory=FakeTokenizer)
    decided: list[tuple[int, int]] = field(default_factory=list)  # [M, N] of each decision

    def encode_text(self, texts: list[str]) -> np.ndarray:
        return np.ones((len(texts), 3))

    def encode_images(self, crops: list[np.ndarray]) -> np.ndarray:
        return np.array([np.full(3, float(c[0, 0, 0])) for c in crops])

    def decide(self, text_feature: np.ndarray, image_features: np.ndarray) -> Decision:
        if np.isnan(image_features).any():
            raise ValueError("a broken crop")
        self.decided.append(image_features.shape[:2])
        weights = np.array([self.scores.get(int(ids[0]), 1.0) for ids in image_features[:, :, 0]])
        return Decision(weights / weights.sum(), np.zeros(image_features.shape[:2], int))

    def view_gain(self, steps: int) -> float:
        return self.gain.get(steps % 8, 0.0)


@dataclass
class FakeRobot:
    """Objects by id at every vantage (or the ones `scenes` says for a vantage); moves to `unreachable` refused,
    and the first `refuse` moves after the initial one."""

    objects: tuple[int, ...] = (1, 2)
    scenes: dict[str, tuple[int, ...]] = field(default_factory=dict)
    unreachable: set[str] = field(default_factory=set)
    refuse: int = 0
    table: dict[str, float] = field(default_factory=lambda: dict(TABLE))
    silent: bool = False
    at: str = "home"
    moves: list[str] = field(default_factory=list)
    departures: list[str | None] = field(default_factory=list)  # each look's leave_for

    def vantages(self) -> dict[str, float]:
        return self.table

    def move(self, vantage: str) -> bool:
        self.moves.append(vantage)
        if vantage in self.unreachable or 1 < len(self.moves) <= 1 + self.refuse:
            return False
        self.at = vantage
        return True

    def look(self, leave_for: str | None = None) -> list[SeenObject]:
        self.departures.append(leave_for)
        if self.silent:
            raise RequestError(Status.CAMERA_TIMEOUT, "no segmented view arrived within 1 s")
        crop = np.full((4, 4, 3), np.nan) if self.at == "broken" else None
        return [SeenObject(i, crop if crop is not None else np.full((4, 4, 3), i, np.uint8), (0.5, 0.1 * i, 0.05),
                           (10 * i, 10, 8, 8)) for i in self.scenes.get(self.at, self.objects)]


def ask(text="the red box", robot=None, model=None, progress=None, seed=0, **settings):
    robot = robot if robot is not None else FakeRobot()
    selector = ReferentSelector(model if model is not None else FakeModel(), SelectorConfig(**settings), seed)
    return selector.answer(text, robot, progress), robot


def test_two_objects_two_views_chooses_the_most_probable():
    model = FakeModel()
    answer, robot = ask(model=model)
    assert answer.status == Status.OK and answer.chosen_id == 1 and answer.chosen_position == (0.5, 0.1, 0.05)
    assert answer.vantages == ["initial", "left_high"] == robot.moves
    assert model.decided == [(2, 1), (2, 2)] and answer.probabilities == pytest.approx([0.8, 0.2])
    assert answer.candidate_ids == [1, 2] and len(answer.estimated_views) == 4
    assert answer.message == "object 1 with p=0.80"
    assert answer.timings.encoding + answer.timings.head == pytest.approx(answer.model_time)


def test_a_low_probability_is_unsure():
    answer, _ = ask(model=FakeModel(scores={1: 1.2, 2: 1.0}))
    assert answer.status == Status.UNSURE and answer.chosen_id == 1


def test_one_view_asks_no_policy():
    answer, robot = ask(num_views=1)
    assert answer.vantages == ["initial"] and robot.moves == ["initial"] and answer.status == Status.OK


@pytest.mark.parametrize("policy", ["fixed", "random"])
def test_a_policy_blind_to_the_decision_lets_the_camera_leave_while_the_first_look_is_segmented(policy):
    answer, robot = ask(policy=policy, second_vantages=("left", "right", "far_left"))
    assert answer.status == Status.OK and robot.departures == [answer.vantages[1], None]
    assert robot.moves == answer.vantages


def test_the_camera_stays_for_the_first_decision_where_the_policy_reads_it_or_no_known_vantage_follows():
    assert ask(policy="next-best-view", stop_confidence=1.0)[1].departures == [None, None]
    assert ask(num_views=1)[1].departures == [None]
    assert ask(fixed_vantage="behind_the_moon")[1].departures == [None]  # the arm's table lacks it


def test_nothing_to_ground_answers_without_the_robot():
    answer, robot = ask("!!! ???")
    assert answer.status == Status.BAD_EXPRESSION and "no letters or digits" in answer.message
    assert robot.moves == [] and answer.chosen_id == 0


def test_no_objects_and_a_single_object():
    empty, _ = ask(robot=FakeRobot(objects=()))
    assert empty.status == Status.NO_OBJECTS and "no object is visible" in empty.message
    single, robot = ask(robot=FakeRobot(objects=(7,)))
    assert single.status == Status.SINGLE_OBJECT and "only object 7" in single.message
    assert single.chosen_id == 7 and single.probabilities == [1.0] and robot.moves == ["initial"]


def test_candidates_are_the_first_views_objects_and_one_missing_later_keeps_its_last_view():
    model = FakeModel()
    robot = FakeRobot(scenes={"left_high": (2, 3)})
    answer, _ = ask(robot=robot, model=model)
    assert answer.candidate_ids == [1, 2] and model.decided[-1] == (2, 2)
    assert [o.id for o in answer.last_view] == [2, 3]


def test_an_unreachable_fixed_vantage_answers_from_one_view():
    answer, robot = ask(robot=FakeRobot(unreachable={"left_high"}))
    assert answer.status == Status.VANTAGE_UNREACHABLE and answer.vantages == ["initial"]
    assert robot.moves == ["initial", "left_high"]
    assert "vantage left_high unreachable (the arm could not reach it): answered from 1 view(s)" in answer.message


def test_a_vantage_the_arms_table_lacks_is_unreachable_without_asking_the_arm():
    answer, robot = ask(fixed_vantage="behind_the_moon")
    assert answer.status == Status.VANTAGE_UNREACHABLE and robot.moves == ["initial"]
    assert "vantage behind_the_moon unreachable (the arm has no vantage point of that name; it has initial, " \
           "left_high" in answer.message
    unknown_table, robot = ask(fixed_vantage="behind_the_moon", robot=FakeRobot(table={},
                                                                               unreachable={"behind_the_moon"}))
    assert robot.moves == ["initial", "behind_the_moon"]  # no table yet: the arm decides
    assert unknown_table.status == Status.VANTAGE_UNREACHABLE


def test_an_unreachable_initial_vantage_looks_from_where_the_camera_is():
    answer, robot = ask(robot=FakeRobot(unreachable={"initial"}))
    assert answer.vantages == ["initial", "left_high"] and answer.status == Status.OK
    assert "could not go to initial (the arm could not reach it): first look from where the camera is" \
        in answer.message


@pytest.mark.parametrize("policy", ["random", "next-best-view"])
def test_a_refused_vantage_makes_the_policy_choose_another_and_two_refusals_end_the_looking(policy):
    second = ("left", "right", "far_left")
    answer, robot = ask(robot=FakeRobot(refuse=1), policy=policy, second_vantages=second, stop_confidence=1.0)
    assert answer.status == Status.VANTAGE_UNREACHABLE and answer.vantages == ["initial", robot.moves[2]]
    assert len(set(robot.moves)) == 3 and f"vantage {robot.moves[1]} unreachable" in answer.message
    answer, robot = ask(robot=FakeRobot(refuse=2), policy=policy, second_vantages=second, stop_confidence=1.0,
                        num_views=3)
    assert answer.status == Status.VANTAGE_UNREACHABLE and answer.vantages == ["initial"]
    assert len(set(robot.moves)) == 3 and answer.message.count("unreachable") == 2


def test_next_best_view_answers_at_once_when_confident_and_otherwise_follows_the_models_gains():
    confident, robot = ask(policy="next-best-view", stop_confidence=0.7)
    assert confident.vantages == ["initial"] and robot.moves == ["initial"]
    assert "confident enough after 1 view(s) (0.80)" in confident.message
    two_steps = FakeModel(gain={2: 1.0, 6: 1.0})
    answer, _ = ask(policy="next-best-view", stop_confidence=1.0, model=two_steps, num_views=2,
                    second_vantages=("far_left", "left_high", "top"))
    assert answer.vantages == ["initial", "left_high"]  # 80 degrees: the two-step view the gains prefer


def test_the_random_policy_is_seeded():
    picks = [ask(policy="random", seed=seed)[0].vantages[1] for seed in range(12)]
    assert picks == [ask(policy="random", seed=seed)[0].vantages[1] for seed in range(12)]
    assert len(set(picks)) > 1


def test_progress_hears_each_stage_and_can_end_the_request():
    heard = []
    answer, _ = ask(progress=lambda stage, vantages: heard.append((stage, list(vantages))))
    assert heard == [(MOVING, []), (LOOKING, []), (DECIDING, ["initial"]), (MOVING, ["initial"]),
                     (LOOKING, ["initial"]), (DECIDING, ["initial", "left_high"])]

    def cancel_second_move(stage, vantages):
        if stage == MOVING and vantages:
            raise RequestError(Status.CANCELED, "the client cancelled the goal before it was answered (moving)")
    cancelled, robot = ask(progress=cancel_second_move)
    assert cancelled.status == Status.CANCELED and "cancelled the goal" in cancelled.message
    assert robot.moves == ["initial"]


def test_a_silent_camera_and_an_internal_failure_are_answers():
    silent, _ = ask(robot=FakeRobot(silent=True))
    assert silent.status == Status.CAMERA_TIMEOUT and "within 1 s" in silent.message
    broken, _ = ask(initial_vantage="broken", robot=FakeRobot(table={}))
    assert broken.status == Status.ERROR and "internal error" in broken.message and "a broken crop" in broken.message


def test_text_with_no_known_word_is_unsure_and_says_why():
    answer, _ = ask("xyzzy 42")
    assert answer.status == Status.UNSURE and answer.chosen_id == 1
    assert "no word of the expression is one the model's text encoder knows" in answer.message
    refused, _ = ask("xyzzy", robot=FakeRobot(unreachable={"left_high"}))
    assert refused.status == Status.VANTAGE_UNREACHABLE  # the worse status stays


def test_a_cut_expression_says_so():
    answer, _ = ask("the red box " * 10, max_expression_chars=20)
    assert answer.expression == "the red box the red" and answer.status == Status.OK
    assert "the expression was cut to its first 20 of 119 characters" in answer.message
    whole, _ = ask("the red box")
    assert "cut" not in whole.message


# The real simulator, segmenter and shipped model.
@pytest.fixture(scope="module")
def sim_robot():
    from snare_ros.launcher import config_dir
    from snare_ros.robots.sim_robot import SimRobot
    from snare_ros.sim.scene import Scene
    from snare_ros.sim.world import SimWorld

    world = SimWorld()
    world.load_scene(Scene.load(config_dir() / "scenes" / "two_blocks.json"))
    yield SimRobot(world)
    world.close()


@pytest.fixture
def robot(sim_robot):
    """The module's robot with a new episode for each test: no test sees another's ids or times."""
    sim_robot.new_scene()
    return sim_robot


@pytest.fixture(scope="module")
def model():
    from snare_ros.models import load_grounding_model

    return load_grounding_model()


def red_box_id(robot) -> int:
    robot.move("initial")
    return min(robot.look(), key=lambda o: o.position[1]).id  # the red box stands at y = -0.08


def test_two_views_of_two_objects(robot, model):
    expected = red_box_id(robot)
    answer = ReferentSelector(model, SelectorConfig()).answer("the red box", robot)
    assert answer.status in (Status.OK, Status.UNSURE), answer.message
    assert answer.chosen_id == expected and answer.vantages == ["initial", "left_high"]
    assert len(answer.probabilities) == 2 and len(answer.estimated_views) == 4


def test_next_best_view_answers_without_moving_when_confident(robot, model):
    config = SelectorConfig(policy="next-best-view", second_vantages=("far_left", "left"), stop_confidence=0.0)
    answer = ReferentSelector(model, config).answer("the red box", robot)
    assert answer.vantages == ["initial"] and "confident enough" in answer.message
    config = SelectorConfig(policy="next-best-view", second_vantages=("far_left", "left"), stop_confidence=1.0)
    azimuths = robot.vantages()
    steps = {name: round((azimuths[name] - azimuths["initial"]) / 45) for name in ("far_left", "left")}
    best = max(steps, key=lambda name: model.view_gain(steps[name]))  # the checkpoint's second-view gains
    assert ReferentSelector(model, config).answer("the red box", robot).vantages == ["initial", best]


def test_an_unknown_vantage_answers_from_one_view(robot, model):
    answer = ReferentSelector(model, SelectorConfig(fixed_vantage="nowhere")).answer("the blue can", robot)
    assert answer.status == Status.VANTAGE_UNREACHABLE and answer.vantages == ["initial"]
    assert "nowhere unreachable (the arm has no vantage point of that name" in answer.message


def test_status_numbers_match_the_message_constants():
    from snare_msgs.msg import GroundingResult

    for status in Status:
        assert getattr(GroundingResult, f"STATUS_{status.name}") == status.value


def test_an_answer_says_where_its_time_went(robot, model):
    """The in-process half of benchmarks/pipeline.py: robot stages in SimRobot, the model's in the Answer."""
    answer = ReferentSelector(model, SelectorConfig()).answer("the red box", robot)
    assert answer.timings.encoding > 0 and answer.timings.head > 0
    assert answer.timings.encoding + answer.timings.head == pytest.approx(answer.model_time)
    times = robot.times
    assert times.rendering > 0 and times.segmentation > 0 and times.motion_sim_s > 0
    assert times.frame_wait == times.transport == times.arm_wait == 0.0
