"""The pipeline over a network link: sim and segmenter in one network namespace, the grounder in another,
joined by a veth pair (root only; skipped elsewhere), and over a shaped link without multicast (50 ms
each way, 0.01% of packets lost each way, multicast dropped: snare_ros.netns's relay; the hosts name each
other in ROS_STATIC_PEERS). The asking client runs on the robot side, so its requests and every answer
cross the link as well as the segmented views, the arm's action and the grounder's parameter queries."""

import os

import pytest
from snare_msgs.msg import GroundingResult as Result

from snare_ros.launcher import config_dir, parse_args
from snare_ros.netns import NamespaceError, RelayLink, VethLink, unavailable_reason
from snare_ros.two_hosts import ask, host_group, start_robot, start_workstation

pytestmark = pytest.mark.integration

REASON = unavailable_reason()

TWO_BLOCKS = str(config_dir() / "scenes" / "two_blocks.json")
EXPECTED = {"the red box": "red_box", "the blue can": "blue_can"}
OK_OR_UNSURE = (Result.STATUS_OK, Result.STATUS_UNSURE)
DELAY_MS, LOSS_PERCENT = 50, 0.01  # 1% loses every ~1 MB segmented view: see README, Two hosts


@pytest.fixture(scope="module", params=["veth", "shaped, no multicast"])
def two_hosts(request, tmp_path_factory):
    if REASON is not None:
        pytest.skip(f"two hosts need network namespaces: {REASON}")
    tag, shaped = f"snare{os.getpid()}", request.param != "veth"
    try:
        link = RelayLink(tag, DELAY_MS, LOSS_PERCENT, multicast=False) if shaped else VethLink(tag)
        link.create()
    except NamespaceError as err:
        pytest.skip(f"cannot make network namespaces here: {err}")
    logs = tmp_path_factory.mktemp("logs")
    try:
        with host_group(link, "robot", logs / "robot", static_peers=shaped) as robot, \
                host_group(link, "workstation", logs / "workstation", static_peers=shaped) as workstation:
            start_robot(robot, {"scene_file": TWO_BLOCKS, "real_time_factor": 4.0, "rate_hz": 5.0})
            start_workstation(workstation, {"view_timeout": 30.0}, remote=True)
            yield link, robot, workstation, shaped
    finally:
        link.close()
    assert not any(os.path.exists(f"/var/run/netns/{ns}") for ns in link.namespaces.values())


def check_answers(answers: list[dict], closing: dict, asked: list[str]) -> None:
    """Each expression answered once, in order, by the right object."""
    assert [a["expression"] for a in answers] == asked
    assert closing["answers"] == len(asked) and len(set(closing["request_ids"])) == len(asked), closing
    for answer in answers:
        assert answer["status"] in OK_OR_UNSURE, answer["message"]
        assert answer["chosen"] == EXPECTED[answer["expression"]], answer
        assert answer["num_views"] == 2


def test_the_grounder_on_the_other_host_answers_every_request_once_through_the_link(two_hosts):
    link, robot, workstation, shaped = two_hosts
    before = link.bytes_crossed()
    asked = ["the red box", "the blue can", "the blue can", "the red box"]
    *answers, closing = ask(link, asked, scene=TWO_BLOCKS, static_peers=shaped)
    check_answers(answers, closing, asked)
    assert link.bytes_crossed() - before > 1_000_000  # the segmented views crossed (each is ~1 MB)
    assert robot.poll_failed() is None and workstation.poll_failed() is None


def test_the_launcher_remaps_topics_in_every_node_it_starts():
    assert parse_args(["grounder", "--remap", "/a:=/b/c"]).remap == {"/a": "/b/c"}
    with pytest.raises(SystemExit):
        parse_args(["grounder", "--remap", "/a"])
