"""Faults around the grounder, in real processes: a stalled arm, killed and restarted nodes, a grounder stopped
with a queue. Every request gets exactly one answer with a clear status, and later requests work."""

import signal

import pytest
from snare_msgs.msg import GroundingResult as Result
from std_msgs.msg import String

from snare_ros.launcher import ProcessGroup, config_dir
from snare_ros.probe import PipelineClient, nearest_object

pytestmark = pytest.mark.integration
TWO_BLOCKS = str(config_dir() / "scenes" / "two_blocks.json")
SIM = {"scene_file": TWO_BLOCKS, "real_time_factor": 4.0, "rate_hz": 5.0}
ANSWERED = (Result.STATUS_OK, Result.STATUS_UNSURE)


@pytest.fixture(scope="module")
def running(ros, tmp_path_factory, start_pipeline):
    with start_pipeline(tmp_path_factory.mktemp("logs"), "fault_test", grounder={"view_timeout": 20.0}) as started:
        yield started


@pytest.fixture(scope="module")
def processes(running):
    return running.group


@pytest.fixture(scope="module")
def client(running):
    return running.client


def process(group: ProcessGroup, name: str):
    """The live process of that node (the latest one started)."""
    return next(n.process for n in reversed(group.processes) if n.name == name)


def restart(group: ProcessGroup, client: PipelineClient, name: str, params: dict | None = None) -> None:
    """Start the node again and wait until it answers (a killed node's endpoints linger in discovery)."""
    group.start(name, params)
    if name == "segmenter":
        client.reset_segmenter(120)
    client.spin_until(client.ground.server_is_ready, 120, f"the grounder after restarting the {name}")


def test_a_parameter_change_while_the_arm_is_stalled_for_6_s_leaves_every_request_answered(client, processes):
    """Issue 13, failure 1: the vantage table's re-read (then a parameter call to the arm) timed out outside the
    request and killed the worker."""
    truth = client.load_scene(TWO_BLOCKS)
    sim = process(processes, "sim")
    sim.send_signal(signal.SIGSTOP)
    try:
        client.set_parameters("grounder", confidence_threshold=0.55)  # while the arm is stalled
        (stalled,) = client.send("the red box")
        pending = stalled.get_result_async()
        spin_for(client, 6.0)
    finally:
        sim.send_signal(signal.SIGCONT)
    try:
        first = client.wait_future(pending, 120, "the stalled request's answer").result.result
        (second,) = client.ask("the blue can")
    finally:
        client.set_parameters("grounder", confidence_threshold=0.6)
    assert first.status in ANSWERED and nearest_object(truth, first.chosen_position) == "red_box", first.message
    assert second.status in ANSWERED and nearest_object(truth, second.chosen_position) == "blue_can"


def test_an_arm_stalled_during_a_request_gives_a_clear_status_and_the_next_request_works(client, processes):
    truth = client.load_scene(TWO_BLOCKS)
    client.set_parameters("grounder", move_timeout=3.0, view_timeout=3.0)
    sim = process(processes, "sim")
    try:
        stalled = during_a_move(client, "the red box", lambda: sim.send_signal(signal.SIGSTOP))
        spin_for(client, 4.0)
    finally:
        sim.send_signal(signal.SIGCONT)
        client.set_parameters("grounder", move_timeout=60.0, view_timeout=20.0)
    assert stalled.status in (Result.STATUS_ERROR, Result.STATUS_CAMERA_TIMEOUT) and "within 3 s" in stalled.message
    (after,) = client.ask("the blue can")
    assert after.status in ANSWERED and nearest_object(truth, after.chosen_position) == "blue_can", after.message


def test_the_segmenter_killed_mid_request_then_restarted(client, processes):
    client.load_scene(TWO_BLOCKS)
    client.set_parameters("grounder", view_timeout=3.0)
    try:
        segmenter = process(processes, "segmenter")
        cut = during_a_move(client, "the red box", segmenter.kill)
    finally:
        client.set_parameters("grounder", view_timeout=20.0)
    assert cut.status == Result.STATUS_CAMERA_TIMEOUT and "/snare/objects within 3 s" in cut.message
    restart(processes, client, "segmenter")
    truth = client.load_scene(TWO_BLOCKS)
    (after,) = client.ask("the blue can")
    assert after.status in ANSWERED and nearest_object(truth, after.chosen_position) == "blue_can", after.message


def test_the_sim_killed_mid_request_then_restarted(client, processes):
    client.load_scene(TWO_BLOCKS)
    client.set_parameters("grounder", move_timeout=5.0, view_timeout=5.0)
    try:
        sim = process(processes, "sim")
        cut = during_a_move(client, "the red box", sim.kill)
    finally:
        client.set_parameters("grounder", move_timeout=60.0, view_timeout=20.0)
    assert cut.status in (Result.STATUS_ERROR, Result.STATUS_CAMERA_TIMEOUT) and "within 5 s" in cut.message
    truth_count = len(client.truth)
    restart(processes, client, "sim", SIM)
    client.spin_until(lambda: len(client.truth) > truth_count, 60, "the restarted sim's ground truth")
    truth = client.load_scene(TWO_BLOCKS)
    (after,) = client.ask("the blue can")
    assert after.status in ANSWERED and nearest_object(truth, after.chosen_position) == "blue_can", after.message


def test_a_grounder_stopped_with_a_queue_answers_all_of_it_and_a_restart_continues_above_its_ids(client, processes):
    client.load_scene(TWO_BLOCKS)
    handles = client.send(*[f"the red box, goal {i}" for i in range(20)])
    pending = [h.get_result_async() for h in handles]
    texts = [f"the blue can, message {i}" for i in range(20)]
    first = len(client.results)
    for text in texts:
        client.expressions.publish(String(data=text))
    client.spin_until(lambda: pending[0].done(), 120, "the first answer")
    grounder = process(processes, "grounder")
    grounder.send_signal(signal.SIGINT)
    client.spin_until(lambda: all(f.done() for f in pending), 30, "every goal's answer")
    goals = [f.result().result.result for f in pending]
    client.spin_until(lambda: sum(r.received_expression in texts for r in client.results[first:]) >= len(texts), 30,
                      "every message's answer")
    assert grounder.wait(30) == 0
    on_topic = [r for r in client.results[first:] if r.received_expression in texts]
    assert sorted(r.received_expression for r in on_topic) == sorted(texts)
    statuses = [r.status for r in goals + on_topic]
    assert goals[0].status in ANSWERED and statuses.count(Result.STATUS_SHUTDOWN) >= 30
    assert set(statuses) <= {*ANSWERED, Result.STATUS_SHUTDOWN}
    assert all("stopped before it could answer" in r.message for r in goals + on_topic
               if r.status == Result.STATUS_SHUTDOWN)
    restart(processes, client, "grounder", {"view_timeout": 20.0})
    (after,) = client.ask("the blue can")
    assert after.status in ANSWERED and after.request_id > max(r.request_id for r in goals + on_topic)


def during_a_move(client: PipelineClient, text: str, fault) -> Result:
    """The answer to a goal with fault() done while the arm makes its first move."""
    client.feedback.clear()
    (handle,) = client.send(text)
    pending = handle.get_result_async()
    client.spin_until(lambda: any(f.stage == "moving" for f in client.feedback), 60, "the first move")
    fault()
    return client.wait_future(pending, 120, "the answer").result.result


def spin_for(client: PipelineClient, seconds: float) -> None:
    try:
        client.spin_until(lambda: False, seconds, "time to pass")
    except TimeoutError:
        pass
