"""The shared node runner with the slowest start-up: a grounder stopped while it loads its model exits cleanly."""

import signal
import subprocess
import sys
import time

import pytest

from snare_ros.launcher import node_env

pytestmark = pytest.mark.integration


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_while_the_grounder_configures_exits_cleanly(tmp_path, sig):
    log = tmp_path / "grounder.log"
    with log.open("w") as out:
        process = subprocess.Popen([sys.executable, "-m", "snare_ros.grounder_node"], env=node_env(), stdout=out,
                                   stderr=subprocess.STDOUT)
    try:
        deadline = time.monotonic() + 60
        while "configuring: loading" not in log.read_text():
            assert time.monotonic() < deadline and process.poll() is None, log.read_text()
            time.sleep(0.05)
        process.send_signal(sig)
        assert process.wait(60) == 0, log.read_text()
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()
    assert "Traceback" not in log.read_text() and "ready:" not in log.read_text()
