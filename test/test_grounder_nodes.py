"""The grounder end to end in real processes: sim (camera + arm), segmenter and grounder."""

import re
import signal
import time

import numpy as np
import pytest
from action_msgs.msg import GoalStatusArray
from rclpy.qos import qos_profile_action_status_default
from snare_msgs.action import Ground
from snare_msgs.msg import GroundingResult as Result
from snare_msgs.msg import SegmentedView
from std_msgs.msg import String

from snare_ros import qos
from snare_ros.launcher import config_dir
from snare_ros.probe import PipelineClient, nearest_object
from snare_ros.ros_io import stamp_seconds
from snare_ros.sim.scene import Scene, SceneObject

pytestmark = pytest.mark.integration
TWO_BLOCKS = str(config_dir() / "scenes" / "two_blocks.json")


@pytest.fixture(scope="module")
def scene_dir(tmp_path_factory):
    """Where tests write scenes: the sim reads scene files from its scene_dirs only."""
    return tmp_path_factory.mktemp("scenes")


@pytest.fixture(scope="module")
def running(ros, tmp_path_factory, scene_dir, start_pipeline):
    scene_dirs = [str(config_dir() / "scenes"), str(scene_dir)]
    with start_pipeline(tmp_path_factory.mktemp("logs"), "grounder_test", sim={"scene_dirs": scene_dirs},
                        grounder={"view_timeout": 30.0}) as started:
        yield started


@pytest.fixture(scope="module")
def processes(running):
    return running.group


@pytest.fixture
def pipeline(running):
    """The module's client, its feedback cleared (every test restores the parameters it changes)."""
    running.client.feedback.clear()
    return running.client


@pytest.fixture
def two_blocks(pipeline) -> dict[str, dict]:
    """The two-blocks scene on the table, whatever an earlier test left there; its ground truth."""
    return pipeline.load_scene(TWO_BLOCKS)


def spin_for(client: PipelineClient, seconds: float) -> None:
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        client.executor.spin_once(timeout_sec=0.05)


def ask(client: PipelineClient, *expressions: str, timeout: float = 120.0, **settings) -> list[Result]:
    """The answers to goals, checking that /snare/referent carries the same ones and nothing after them."""
    answers = client.ask(*expressions, timeout=timeout, **settings)
    # ROS 2 strings end at a NUL: rclpy cuts the text in the sender.
    assert [a.received_expression for a in answers] == [t.split("\x00")[0] for t in expressions]
    ids = {a.request_id for a in answers}

    def on_topic() -> list[Result]:
        return [r for r in client.results if r.request_id in ids]
    client.spin_until(lambda: len(on_topic()) >= len(answers), 10, "the answers on the topic")
    assert on_topic() == answers  # once each, in order
    return answers


def test_an_obvious_expression_selects_the_right_object_and_the_gripper_ends_above_it(pipeline, two_blocks):
    truth = two_blocks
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


def test_the_arm_sets_off_for_the_second_vantage_while_the_first_view_is_segmented(pipeline, two_blocks):
    statuses = pipeline.subscribe(GoalStatusArray, "arm/move_to_vantage/_action/status",
                                  qos_profile_action_status_default)
    views = pipeline.subscribe(SegmentedView, "snare/objects", qos.SENSOR)
    spin_for(pipeline, 1.0)
    asked = time.time()
    (result,) = ask(pipeline, "the red box")
    assert list(result.vantage_points) == ["initial", "left_high"], result.message
    accepted = sorted({stamp_seconds(s.goal_info.stamp) for m in statuses for s in m.status_list} - {0.0})
    first, second = [t for t in accepted if t > asked][:2]  # the goals' acceptance by the arm
    first_view = next(v for v in views if stamp_seconds(v.header.stamp) > first)
    # the first look's frame was captured before the arm left, and segmented after
    assert stamp_seconds(first_view.header.stamp) < second < stamp_seconds(first_view.segmented)


@pytest.mark.parametrize("text,status", [
    ("", Result.STATUS_BAD_EXPRESSION),
    ("   \t\n ", Result.STATUS_BAD_EXPRESSION),
    ("🍺🍺🍺", Result.STATUS_BAD_EXPRESSION),
    ("\x00\x01\x02", Result.STATUS_BAD_EXPRESSION),
])
def test_expressions_with_nothing_to_ground_get_a_clear_status(pipeline, text, status):
    (result,) = ask(pipeline, text)
    assert result.status == status and "expression" in result.message and result.chosen_id == 0


def test_long_and_odd_expressions_are_answered(pipeline, two_blocks):
    long, odd = ask(pipeline, "the red box " * 834, "the 🍺 red\u200b box\x07")
    assert len("the red box " * 834) >= 10000
    for result in (long, odd):
        assert result.status in (Result.STATUS_OK, Result.STATUS_UNSURE), result.message
        assert result.chosen_id in result.candidate_ids
    assert len(long.expression) <= 1000 and "cut to its first 1000 of 10007 characters" in long.message
    assert "\x07" not in odd.expression and "\u200b" not in odd.expression and "cut" not in odd.message


def test_text_with_no_word_the_model_knows_is_unsure_and_says_why(pipeline, two_blocks):
    for result in ask(pipeline, "42", "红色的盒子", "красная коробка"):
        assert result.status == Result.STATUS_UNSURE and "no word of the expression" in result.message
        assert result.chosen_id in result.candidate_ids  # still the best guess, for the arm to show


def test_no_object_and_a_single_object(pipeline, scene_dir):
    pipeline.load_scene("")
    (empty,) = ask(pipeline, "the red box")
    assert empty.status == Result.STATUS_NO_OBJECTS and "no object" in empty.message
    one = scene_dir / "one.json"
    mug = SceneObject("mug", 0.5, 0.0, 0.0, "cylinder", (0.07, 0.07, 0.1), (0.9, 0.9, 0.1))
    one.write_text(Scene((mug,)).to_json())
    truth = pipeline.load_scene(str(one))
    (single,) = ask(pipeline, "the yellow mug")
    assert single.status == Result.STATUS_SINGLE_OBJECT and "only object" in single.message
    assert nearest_object(truth, single.chosen_position) == "mug" and list(single.probabilities) == [1.0]


def test_an_unreachable_vantage_answers_from_one_view_and_says_so(pipeline, two_blocks):
    truth = two_blocks
    pipeline.set_parameters("grounder", fixed_vantage="behind_the_moon")
    try:
        (result,) = ask(pipeline, "the red box")
    finally:
        pipeline.set_parameters("grounder", fixed_vantage="left_high")
    assert result.status == Result.STATUS_VANTAGE_UNREACHABLE
    assert "behind_the_moon unreachable" in result.message and result.num_views == 1
    # Named from the table the arm publishes on arm/vantages, without asking the arm to move there.
    names = result.message.split("the arm has no vantage point of that name; it has ", 1)[1].split(")")[0]
    assert {"initial", "left_high", "far_right"} <= set(names.split(", "))
    assert nearest_object(truth, result.chosen_position) == "red_box"


def test_silent_perception_times_out_with_a_message_and_the_grounder_recovers(pipeline, processes, two_blocks):
    """No segmented view comes while the segmenter is stopped; the next request after it resumes is answered."""
    segmenter = next(n for n in processes.processes if n.name == "segmenter")
    pipeline.set_parameters("grounder", view_timeout=3.0)
    segmenter.process.send_signal(signal.SIGSTOP)
    try:
        (silent,) = ask(pipeline, "the red box")
    finally:
        segmenter.process.send_signal(signal.SIGCONT)
        pipeline.set_parameters("grounder", view_timeout=30.0)
    assert silent.status == Result.STATUS_CAMERA_TIMEOUT and "within 3 s" in silent.message
    (after,) = ask(pipeline, "the blue can")
    assert after.status in (Result.STATUS_OK, Result.STATUS_UNSURE)


def test_goals_see_their_stages_and_can_be_cancelled_queued_or_running(pipeline, two_blocks):
    running, queued, after = pipeline.send("the red box", "the blue can", "the blue can")
    queued_cancel = queued.cancel_goal_async()
    pipeline.spin_until(lambda: any(f.stage == "moving" for f in pipeline.feedback), 60, "the first move")
    running_cancel = running.cancel_goal_async()
    pipeline.wait_future(running_cancel, 30, "the cancel")
    pipeline.wait_future(queued_cancel, 30, "the cancel")
    first, second, third = pipeline.results_of([running, queued, after])
    assert first.status == Result.STATUS_CANCELED and "cancelled the goal before it was answered" in first.message
    assert second.status == Result.STATUS_CANCELED and "while it was queued" in second.message
    assert third.status in (Result.STATUS_OK, Result.STATUS_UNSURE), third.message
    stages = [f.stage for f in pipeline.feedback]
    assert stages[0] == "queued" and {"moving", "looking", "deciding"} <= set(stages)
    # The first goal may start moving before the next two arrive: only the queued feedbacks are ordered.
    assert [f.queued_ahead for f in pipeline.feedback if f.stage == "queued"] == [0, 1, 2]
    assert ["initial"] in [list(f.vantage_points) for f in pipeline.feedback if f.stage == "deciding"]


def test_a_goal_brings_its_own_settings(pipeline, two_blocks):
    (one,) = ask(pipeline, "the red box", num_views=1)
    (bad,) = ask(pipeline, "the red box", view_policy="greedy")
    assert one.num_views == 1 and one.status in (Result.STATUS_OK, Result.STATUS_UNSURE)
    assert bad.status == Result.STATUS_ERROR and "the goal's settings" in bad.message and "greedy" in bad.message


def test_views_with_unusable_objects_are_ignored_with_a_warning(pipeline, processes, two_blocks):
    from sensor_msgs.msg import Image
    from snare_msgs.msg import SegmentedObject, SegmentedView, VantagePoint, VantageTable

    from snare_ros import qos

    truth = two_blocks
    bad = pipeline.node.create_publisher(SegmentedView, "/snare/objects", qos.RESULTS)
    bad_table = pipeline.node.create_publisher(VantageTable, "/arm/vantages", qos.LATCHED)
    readable = Image(encoding="rgb8", width=1, height=1, step=3, data=bytes(3))
    objects = [SegmentedObject(id=i, crop=readable) for i in (7, 7, 0)]
    objects[1].centroid.x = float("nan")
    objects.append(SegmentedObject(id=9, crop=Image(encoding="bgra8", width=2, height=2, step=8, data=bytes(16))))
    pipeline.spin_until(lambda: bad.get_subscription_count() > 0 and bad_table.get_subscription_count() > 0, 10,
                        "the grounder")
    try:
        bad_table.publish(VantageTable(vantages=[VantagePoint(name="left_high", azimuth_deg=float("nan"))]))
        for _ in range(5):
            view = SegmentedView(objects=objects)
            view.header.stamp = pipeline.node.get_clock().now().to_msg()
            bad.publish(view)
        (result,) = ask(pipeline, "the red box")
    finally:
        pipeline.node.destroy_publisher(bad_table)
    assert nearest_object(truth, result.chosen_position) == "red_box" and {7, 9}.isdisjoint(result.candidate_ids)
    assert result.num_views == 2  # the second vantage still comes from the arm's last good table
    log = next(n.log for n in processes.processes if n.name == "grounder").read_text()
    assert "ignoring a view on /snare/objects" in log and "ids [7] appear more than once" in log
    assert "id 0" in log and "not finite" in log and "objects [9] have a crop that cannot be read" in log
    assert "ignoring a vantage table" in log and "['left_high'] have an azimuth that is not finite" in log


def test_a_burst_of_50_expressions_gets_50_results_in_order(pipeline, two_blocks):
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


@pytest.mark.parametrize("name,value", [
    ("num_views", 0), ("num_views", "two"), ("view_policy", "greedy"), ("confidence_threshold", 2.0),
    ("view_timeout", -1.0), ("move_timeout", float("nan")), ("checkpoint", "/etc/passwd"), ("model", "match"),
    ("seed", 3), ("max_expression_chars", 0),
])
def test_bad_run_time_parameters_are_refused_and_the_grounder_keeps_answering(pipeline, name, value):
    with pytest.raises(ValueError, match="refused"):
        pipeline.set_parameters("grounder", **{name: value})
    (after,) = ask(pipeline, "!?")
    assert after.status == Result.STATUS_BAD_EXPRESSION


def test_bad_grounder_parameters_and_checkpoints_stop_start_up_with_a_message(tmp_path):
    import subprocess
    import sys

    from snare_ros.launcher import node_env

    broken = tmp_path / "broken.pt"
    broken.write_bytes(b"not a checkpoint")
    for arg, message in ((f"checkpoint:={broken}", str(broken)), ("view_policy:=greedy", "view_policy"),
                         ("model:=transformer", "head"), ("num_views:=0", "num_views")):
        done = subprocess.run([sys.executable, "-m", "snare_ros.grounder_node", "--ros-args", "-p", arg],
                              env=node_env(), capture_output=True, text=True, timeout=120)
        assert done.returncode == 2, done.stderr[-2000:]
        assert message in done.stderr and "Traceback" not in done.stderr
        assert len([line for line in done.stderr.splitlines() if line.startswith("error:")]) == 1


def test_with_autostart_off_the_grounder_waits_for_a_lifecycle_manager(pipeline, tmp_path):
    """A second grounder in a namespace of its own, beside the pipeline's: unconfigured until a lifecycle manager
    configures it, then inactive (requests answered ERROR), answering once active, back to unconfigured on
    cleanup."""
    from lifecycle_msgs.msg import State, Transition
    from lifecycle_msgs.srv import ChangeState, GetState

    from snare_ros import qos
    from snare_ros.launcher import ProcessGroup

    ns = "/lifecycle_test"
    node = pipeline.node
    get_state = node.create_client(GetState, f"{ns}/grounder/get_state")
    change_state = node.create_client(ChangeState, f"{ns}/grounder/change_state")
    results = pipeline.subscribe(Result, f"{ns}/snare/referent", qos.KEEP_EVERY)
    expressions = node.create_publisher(String, f"{ns}/snare/expression", qos.KEEP_EVERY)

    def state() -> int:
        # Asked again until answered: a response can be dropped while discovery is under way ("failed to send
        # response (timeout)"), and asking for the state changes nothing.
        return pipeline.call_idempotent(get_state, GetState.Request(), 30, "the state").current_state.id

    def transition(transition_id: int) -> None:
        reply = pipeline.wait_future(change_state.call_async(ChangeState.Request(
            transition=Transition(id=transition_id))), 120, f"transition {transition_id}")
        assert reply.success

    def answer_to(text: str) -> Result:
        count = len(results)
        expressions.publish(String(data=text))
        pipeline.spin_until(lambda: len(results) > count, 30, "the answer")
        return results[-1]

    with ProcessGroup(tmp_path) as group:
        group.start("grounder", {"autostart": False}, remaps={"__ns": ns})
        pipeline.spin_until(get_state.service_is_ready, 60, "the second grounder's lifecycle services")
        assert state() == State.PRIMARY_STATE_UNCONFIGURED
        transition(Transition.TRANSITION_CONFIGURE)
        assert state() == State.PRIMARY_STATE_INACTIVE
        pipeline.spin_until(lambda: expressions.get_subscription_count() > 0, 30, "its expression subscription")
        inactive = answer_to("the red box")
        assert inactive.status == Result.STATUS_ERROR and "inactive" in inactive.message
        transition(Transition.TRANSITION_ACTIVATE)
        assert answer_to("!?").status == Result.STATUS_BAD_EXPRESSION
        transition(Transition.TRANSITION_DEACTIVATE)
        assert answer_to("!?").status == Result.STATUS_ERROR
        transition(Transition.TRANSITION_CLEANUP)
        assert state() == State.PRIMARY_STATE_UNCONFIGURED
        pipeline.spin_until(lambda: expressions.get_subscription_count() == 0, 30, "its subscription to go")
        assert group.stop() == {"grounder": 0}


def unique_nonsense(client: int, i: int) -> str:
    """A text of its own per (client, i) with no letter or digit: answered BAD_EXPRESSION without the robot."""
    return "~" * (client + 1) + " " + "".join("!@#$%^&*()"[int(d)] for d in str(i))


def test_1000_goals_and_1000_messages_from_four_clients_at_once_are_each_answered_once_in_order(pipeline):
    """The queue under load, fast: answers that need no robot, so that the test measures the interfaces."""
    clients = [PipelineClient(f"burst_{k}") for k in range(4)]
    try:
        for client in clients:
            client.wait_ready()
        per_client = 250
        goals, published = [], []
        for k, client in enumerate(clients):
            goals.append([client.ground.send_goal_async(Ground.Goal(expression=unique_nonsense(k, i)))
                          for i in range(per_client)])
            published.append([unique_nonsense(k, per_client + i) for i in range(per_client)])
            for text in published[-1]:
                client.expressions.publish(String(data=text))
        handles = spin_all(clients, [f for fs in goals for f in fs])
        assert all(h.accepted for h in handles)
        answers = spin_all(clients, [h.get_result_async() for h in handles])
        results = [a.result.result for a in answers]
        sent = [unique_nonsense(k, i) for k in range(4) for i in range(per_client)]
        assert [r.received_expression for r in results] == sent  # each goal got its own answer
        assert all(r.status == Result.STATUS_BAD_EXPRESSION for r in results)
        texts = set(sent) | {t for ts in published for t in ts}
        spin_all(clients, [], lambda: sum(r.received_expression in texts for r in clients[0].results) >= 2000)
        on_topic = [r for r in clients[0].results if r.received_expression in texts]
        assert len(on_topic) == 2000 and len({r.request_id for r in on_topic}) == 2000
        assert [r.request_id for r in on_topic] == sorted(r.request_id for r in on_topic)  # answered in id order
        by_text = {r.received_expression: r.request_id for r in on_topic}
        for k in range(4):  # each client's goals, and each client's messages, in the order it sent them
            for texts_in_order in ([unique_nonsense(k, i) for i in range(per_client)], published[k]):
                ids = [by_text[t] for t in texts_in_order]
                assert ids == sorted(ids)
    finally:
        for client in clients:
            client.close()


def spin_all(clients: list[PipelineClient], futures: list, done=None, timeout: float = 300.0) -> list:
    """Spin every client until the futures are done (or done() holds); their results."""
    done = done or (lambda: all(f.done() for f in futures))
    deadline = time.monotonic() + timeout
    while not done():
        assert time.monotonic() < deadline, "timed out"
        for client in clients:
            client.executor.spin_once(timeout_sec=0.01)
    return [f.result() for f in futures]


def test_messages_a_publisher_overwrote_before_sending_are_reported_with_their_count(pipeline, processes):
    """A shallow publisher outrunning a stalled grounder: each message is answered or counted lost in a warning
    (the grounder's log says which), none vanishes in silence."""
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

    shallow = pipeline.node.create_publisher(String, "/snare/expression", QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=5, reliability=ReliabilityPolicy.RELIABLE))
    pipeline.spin_until(lambda: shallow.get_subscription_count() > 0, 10, "the grounder")
    grounder = next(n for n in processes.processes if n.name == "grounder")

    def answered_count() -> int:
        return len(re.findall(r"#\d+ '~{6} [^']*': bad_expression", grounder.log.read_text()))

    # rclpy does not name a message's publisher, so the grounder follows runs of sequence numbers. Earlier
    # tests' publishers left runs up to 250: first carry this publisher's run past them, five at a time
    # (its history), so that the skip below is credited to it and the count can be checked exactly.
    priming = [unique_nonsense(5, 10000 + i) for i in range(300)]
    for start in range(0, len(priming), 5):
        for text in priming[start:start + 5]:
            shallow.publish(String(data=text))
        pipeline.spin_until(lambda n=start + 5: answered_count() >= n, 60, "the priming messages")
    texts = [unique_nonsense(5, i) for i in range(2000)]
    grounder.process.send_signal(signal.SIGSTOP)  # it takes nothing: the publisher's history overflows
    try:
        for text in texts:
            shallow.publish(String(data=text))
        spin_for(pipeline, 1.0)
    finally:
        grounder.process.send_signal(signal.SIGCONT)

    def accounted() -> tuple[int, int]:
        log = grounder.log.read_text()
        lost = sum(int(m) for m in re.findall(r"(\d+) expression\(s\) on /snare/expression were lost", log))
        return answered_count() - len(priming), lost
    pipeline.spin_until(lambda: sum(accounted()) >= len(texts), 120, "every message answered or counted lost")
    spin_for(pipeline, 1.0)
    answered, lost = accounted()
    assert answered + lost == len(texts) and lost > 0, (answered, lost)
