"""The grounder end to end in real processes: sim (camera + arm), segmenter and grounder."""

import time

import numpy as np
import pytest
from snare_msgs.msg import GroundingResult as Result

from snare_ros.launcher import ProcessGroup, config_dir
from snare_ros.probe import PipelineClient, nearest_object
from snare_ros.sim.scene import Scene, SceneObject

TWO_BLOCKS = str(config_dir() / "scenes" / "two_blocks.json")


@pytest.fixture(scope="module")
def pipeline(ros, tmp_path_factory):
    with ProcessGroup(tmp_path_factory.mktemp("logs")) as group:
        group.start("sim", {"scene_file": TWO_BLOCKS, "real_time_factor": 4.0, "rate_hz": 5.0})
        group.start("segmenter")
        group.start("grounder", {"view_timeout": 30.0})
        client = PipelineClient("grounder_test")
        client.wait_ready()
        yield client
        client.close()


def ask(client: PipelineClient, *expressions: str, timeout: float = 120.0) -> list[Result]:
    """The results of expressions, checking that no extra result follows them."""
    answers = client.ask(*expressions, timeout=timeout)
    time.sleep(0.5)
    client.executor.spin_once(timeout_sec=0.1)
    assert client.results[-len(expressions):] == answers
    return answers


def test_an_obvious_expression_selects_the_right_object_and_the_gripper_ends_above_it(pipeline):
    truth = pipeline.load_scene(TWO_BLOCKS)
    red, blue = ask(pipeline, "the red box", "the blue can")
    for result, expected in ((red, "red_box"), (blue, "blue_can")):
        assert result.status in (Result.STATUS_OK, Result.STATUS_UNSURE), result.message
        assert nearest_object(truth, result.chosen_position) == expected, result.message
        assert result.num_views == 2 and list(result.vantage_points) == ["initial", "left_high"]
        assert sorted(result.candidate_ids) == [1, 2] and abs(sum(result.probabilities) - 1) < 1e-4
        assert len(result.estimated_views) == 2 * 2
        assert result.total_time >= result.motion_time + result.model_time
    target = truth["blue_can"]["position"]
    pipeline.spin_until(lambda: np.hypot(pipeline.hand[-1].pose.position.x - target[0],
                                         pipeline.hand[-1].pose.position.y - target[1]) < 0.02, 60,
                        "the gripper above the blue can")
    assert pipeline.hand[-1].pose.position.z > target[2] + 0.1
    assert pipeline.debug and pipeline.debug[-1].encoding == "rgb8"


@pytest.mark.parametrize("text,status", [
    ("", Result.STATUS_BAD_EXPRESSION),
    ("   \t\n ", Result.STATUS_BAD_EXPRESSION),
    ("🍺🍺🍺", Result.STATUS_BAD_EXPRESSION),
    ("\x00\x01\x02", Result.STATUS_BAD_EXPRESSION),
])
def test_expressions_with_nothing_to_ground_get_a_clear_status(pipeline, text, status):
    (result,) = ask(pipeline, text)
    assert result.status == status and "expression" in result.message and result.chosen_id == 0


def test_long_and_odd_expressions_are_answered(pipeline):
    long, odd, scripts = ask(pipeline, "the red box " * 834, "the 🍺 red\u200b box\x07", "красная коробка 红色的盒子")
    assert len("the red box " * 834) >= 10000
    for result in (long, odd, scripts):
        assert result.status in (Result.STATUS_OK, Result.STATUS_UNSURE), result.message
        assert result.chosen_id in result.candidate_ids
    assert len(long.expression) <= 1000
    assert "\x07" not in odd.expression and "\u200b" not in odd.expression


def test_no_object_and_a_single_object(pipeline, tmp_path):
    pipeline.load_scene("")
    (empty,) = ask(pipeline, "the red box")
    assert empty.status == Result.STATUS_NO_OBJECTS and "no object" in empty.message
    one = tmp_path / "one.json"
    mug = SceneObject("mug", 0.5, 0.0, 0.0, "cylinder", (0.07, 0.07, 0.1), (0.9, 0.9, 0.1))
    one.write_text(Scene((mug,)).to_json())
    truth = pipeline.load_scene(str(one))
    (single,) = ask(pipeline, "the yellow mug")
    assert single.status == Result.STATUS_SINGLE_OBJECT and "only object" in single.message
    assert nearest_object(truth, single.chosen_position) == "mug" and list(single.probabilities) == [1.0]


def test_an_unreachable_vantage_answers_from_one_view_and_says_so(pipeline):
    truth = pipeline.load_scene(TWO_BLOCKS)
    pipeline.set_parameters("grounder", fixed_vantage="behind_the_moon")
    try:
        (result,) = ask(pipeline, "the red box")
    finally:
        pipeline.set_parameters("grounder", fixed_vantage="left_high")
    assert result.status == Result.STATUS_VANTAGE_UNREACHABLE
    assert "behind_the_moon unreachable" in result.message and result.num_views == 1
    assert nearest_object(truth, result.chosen_position) == "red_box"


def test_a_silent_camera_times_out_with_a_message_and_the_grounder_recovers(pipeline):
    pipeline.load_scene(TWO_BLOCKS)
    pipeline.set_parameters("grounder", view_timeout=3.0)
    pipeline.set_parameters("camera", rate_hz=0.01)
    try:
        (silent,) = ask(pipeline, "the red box")
    finally:
        pipeline.set_parameters("camera", rate_hz=5.0)
        pipeline.set_parameters("grounder", view_timeout=30.0)
    assert silent.status == Result.STATUS_CAMERA_TIMEOUT and "within 3 s" in silent.message
    (after,) = ask(pipeline, "the blue can")
    assert after.status in (Result.STATUS_OK, Result.STATUS_UNSURE)


def test_a_burst_of_50_expressions_gets_50_results_in_order(pipeline):
    pipeline.load_scene(TWO_BLOCKS)
    pipeline.set_parameters("arm", pregrasp=False)
    pipeline.set_parameters("grounder", num_views=1)
    try:
        texts = [f"the {'red box' if i % 2 else 'blue can'} number {i}" for i in range(50)]
        results = ask(pipeline, *texts, timeout=400)
    finally:
        pipeline.set_parameters("grounder", num_views=2)
        pipeline.set_parameters("arm", pregrasp=True)
    ids = [r.request_id for r in results]
    assert ids == sorted(ids) and len(set(ids)) == 50 and ids[-1] - ids[0] == 49
    assert [r.expression for r in results] == texts
    assert all(r.status in (Result.STATUS_OK, Result.STATUS_UNSURE) for r in results), \
        [(r.request_id, r.status, r.message) for r in results if r.status > Result.STATUS_UNSURE]


def test_bad_grounder_parameters_and_checkpoints_stop_start_up_with_a_message(tmp_path):
    import subprocess
    import sys

    from snare_ros.launcher import node_env

    broken = tmp_path / "broken.pt"
    broken.write_bytes(b"not a checkpoint")
    for arg, message in ((f"checkpoint:={broken}", str(broken)), ("view_policy:=greedy", "view_policy"),
                         ("model:=transformer", "head")):
        done = subprocess.run([sys.executable, "-m", "snare_ros.grounder_node", "--ros-args", "-p", arg],
                              env=node_env(), capture_output=True, text=True, timeout=120)
        assert done.returncode == 2, done.stderr[-2000:]
        assert message in done.stderr and "Traceback" not in done.stderr
