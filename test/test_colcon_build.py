"""What a ROS user gets: `colcon build` of both packages, and the executables `ros2 run` would start."""

import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from rcl_interfaces.srv import ListParameters

from snare_ros.bringup import HOSTED_NODES
from snare_ros.probe import Probe

pytestmark = pytest.mark.integration

REPO = Path(__file__).resolve().parent.parent
VENV = Path(sys.prefix)
# What each executable brings up: the camera and the arm each come with a sim node of their own.
EXECUTABLES = {**{exe: {node.NAME for node in nodes} for exe, nodes in HOSTED_NODES.items()},
               "segmenter": {"segmenter"}, "grounder": {"grounder"}}


@pytest.fixture(scope="module")
def workspace(tmp_path_factory):
    """A colcon workspace with a clean copy of this repository in src/, built as the README says."""
    ws = tmp_path_factory.mktemp("ws")
    src = ws / "src" / "snare_ros"
    files = subprocess.run(["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"], cwd=REPO,
                           check=True, capture_output=True, text=True).stdout.split("\0")
    for name in filter(None, files):
        if (REPO / name).is_file():
            (src / name).parent.mkdir(parents=True, exist_ok=True)
            (src / name).write_bytes((REPO / name).read_bytes())
    env = {**os.environ, "PATH": f"{VENV / 'bin'}:{os.environ['PATH']}", "CMAKE_PREFIX_PATH": str(VENV),
           "AMENT_PREFIX_PATH": str(VENV)}
    build = subprocess.run(["colcon", "build", "--base-paths", "src/snare_ros", "src/snare_ros/msg_defs",
                            "--cmake-args", "-DBUILD_TESTING=OFF"], cwd=ws, env=env, capture_output=True,
                           text=True, timeout=600)
    assert build.returncode == 0, build.stdout[-3000:] + build.stderr[-3000:]
    return ws, env


def test_colcon_finds_and_builds_both_packages(workspace):
    ws, env = workspace
    listed = subprocess.run(["colcon", "list", "--names-only", "--base-paths", "src/snare_ros",
                             "src/snare_ros/msg_defs"], cwd=ws, env=env, capture_output=True, text=True)
    assert sorted(listed.stdout.split()) == ["snare_msgs", "snare_ros"]
    assert (ws / "install/snare_ros/share/ament_index/resource_index/packages/snare_ros").exists()
    assert (ws / "install/snare_ros/share/snare_ros/launch/pipeline.launch.py").exists()
    for message in ("_grounding_result.py", "_vantage_table.py", "_vantage_point.py"):
        assert list((ws / "install/snare_msgs").rglob(f"snare_msgs/msg/{message}")), message


@pytest.fixture(scope="module")
def probe(ros):
    made = Probe("colcon_probe")
    yield made
    made.close()


@pytest.mark.parametrize("executable", EXECUTABLES)
def test_each_executable_starts_as_ros2_run_would(workspace, probe, executable):
    ws, env = workspace
    exe = ws / "install/snare_ros/lib/snare_ros" / executable
    assert exe.is_file() and os.access(exe, os.X_OK)
    script = f"source install/setup.bash && exec {exe}"
    proc = subprocess.Popen(["bash", "-c", script], cwd=ws, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, start_new_session=True)
    try:
        wait_until_up(probe, proc, EXECUTABLES[executable])
        os.killpg(proc.pid, signal.SIGINT)
        out, _ = proc.communicate(timeout=60)  # a clean exit; 20 s was once too short for the segmenter under load
    finally:  # a failed start must not leave nodes running into the next tests
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    assert proc.returncode == 0, out
    assert f"{ws}/install/snare_ros" in _imported_from(ws, env)


def wait_until_up(probe: Probe, proc: subprocess.Popen, nodes: set[str]) -> None:
    """Until exactly these nodes are in the graph (an earlier executable's have left it) and each answers
    list_parameters: the executable spins once every node is built (the grounder's model loaded)."""

    def names() -> set[str]:
        assert proc.poll() is None, proc.stdout.read()
        return set(probe.node.get_node_names()) - {"colcon_probe"}

    try:
        probe.spin_until(lambda: names() == nodes, 120, f"the nodes {', '.join(sorted(nodes))}")
    except TimeoutError as err:
        raise AssertionError(f"{err}; the graph has {', '.join(sorted(names()))}") from err
    for node in nodes:
        client = probe.node.create_client(ListParameters, f"/{node}/list_parameters")
        probe.spin_until(client.service_is_ready, 60, f"/{node}/list_parameters")
        probe.wait_future(client.call_async(ListParameters.Request()), 120, f"{node} to answer")
        probe.node.destroy_client(client)


def _imported_from(ws: Path, env: dict) -> str:
    """Where the sourced workspace imports snare_ros from (the install space, not the venv's editable copy)."""
    done = subprocess.run(["bash", "-c", "source install/setup.bash && python3 -c "
                           "'import snare_ros.sim_node as m; print(m.__file__)'"], cwd=ws, env=env,
                          capture_output=True, text=True)
    return done.stdout
