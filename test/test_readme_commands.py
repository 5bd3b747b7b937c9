"""Every command README.md shows runs as written, long enough to see it work, so that the manual and the code
cannot drift apart.

The commands are read from the README itself: the lines of its bash blocks and the inline commands of its prose
and tables. Each must match one rule below: run as written; run with its smallest size (long runs, after their
--help); started and asked one expression (the pipeline); or exempt, with the reason. A command the README gains
without a rule fails here until it gets one.
"""

from __future__ import annotations

import json
import os
import re
import shlex
import signal
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path

import pytest
from snare_msgs.msg import GroundingResult

from snare_ros.probe import PipelineClient

pytestmark = pytest.mark.integration  # the demo and the pipeline commands start node processes

ROOT = Path(__file__).resolve().parent.parent
README = ROOT / "README.md"
COMMAND = re.compile(r"^(\./run\.sh|\.venv/bin/\S+|benchmarks/\S+\.py|ros2|colcon|cd|source)( |$)")
ROS_INSTALL = ("needs a ROS 2 install (ros2cli, launch, colcon workspaces are not on PyPI); test_colcon_build.py "
               "runs the README's colcon build and starts the installed executables the way ros2 run does")


def readme_commands(text: str) -> list[str]:
    """The shell commands of a README: bash-block lines (continuations joined, comments cut) and inline code
    spans of prose and tables that start like a command."""
    commands = []
    for block in re.findall(r"```bash\n(.*?)```", text, re.S):
        for line in block.replace("\\\n", " ").splitlines():
            command = " ".join(shlex.split(line, comments=True)) if line.strip() else ""
            if command:
                commands.append(command)
    prose = re.sub(r"```.*?```", "", text, flags=re.S)
    for span in re.findall(r"`([^`]+)`", prose):
        command = " ".join(span.split())
        if COMMAND.match(command) and " " in command:
            commands.append(command)
    return list(dict.fromkeys(commands))


def with_options(command: str, options: dict[str, str]) -> list[str]:
    """command's words with each option's value replaced by options' (options it lacks are appended)."""
    words = shlex.split(command)
    for option, value in options.items():
        if option in words:
            words[words.index(option) + 1] = value
        else:
            words += [option, value]
    return words


def in_this_venv(words: list[str]) -> list[str]:
    """.venv/bin/x as this test's venv's x (the same in CI); a benchmark run with its python, as the README says."""
    if words[0].startswith("benchmarks/"):
        return [sys.executable] + words
    if words[0].startswith(".venv/bin/"):
        return [str(Path(sys.executable).parent / words[0].removeprefix(".venv/bin/"))] + words[1:]
    return words


def run(words: list[str], timeout: float) -> subprocess.CompletedProcess:
    return subprocess.run(in_this_venv(words), cwd=ROOT, env=environment(), capture_output=True, text=True,
                          timeout=timeout)


def environment() -> dict[str, str]:
    """What run.sh sets; this run's ROS domain comes with os.environ (conftest.py)."""
    return {**os.environ, "FASTRTPS_DEFAULT_PROFILES_FILE": str(ROOT / "config" / "fastdds.xml"),
            "HF_HUB_OFFLINE": "1"}


def assert_help(command: str) -> None:
    words = shlex.split(command)
    end = next((i for i, w in enumerate(words) if w.startswith("--")), len(words))
    done = run(words[:end] + ["--help"], timeout=120)
    assert done.returncode == 0 and "usage:" in done.stdout, done.stderr


@dataclass
class Rule:
    """How the README commands matching pattern are checked."""

    pattern: str
    kind: str  # "run", "smaller", "needs-data", "pipeline", "help", "exempt"
    options: dict[str, str] = field(default_factory=dict)  # for "smaller" and "run": values replaced
    why: str = ""


RULES = [
    Rule(r"^(cd|source|colcon|ros2(?! topic (pub|echo) ))( |$)", "exempt", why=ROS_INSTALL),
    Rule(r"^ros2 topic pub ", "exempt", why="ros2cli is not on PyPI: the pipeline test publishes this very message"),
    Rule(r"^ros2 topic echo ", "exempt", why="ros2cli is not on PyPI: the pipeline test reads this topic"),
    Rule(r"^\./run\.sh test( -m .*)?$", "exempt", why="the test suite this test is part of (or its unit lane)"),
    Rule(r"^\./run\.sh demo$", "run", {"--scenes": "1", "--dataset": "{tiny}", "--out": "{tmp}/demo"},
         why="one scene of the tiny dataset: set-up (seconds when done) and the whole demo"),
    Rule(r"^\.venv/bin/python -m snare_ros\.demo( |$)", "help", why="what ./run.sh demo runs, run there"),
    Rule(r"^export ROS_DOMAIN_ID=", "exempt", why="two hosts' environment: test_two_hosts.py sets it in two network "
                                                  "namespaces"),
    Rule(r"^\.venv/bin/python -m snare_ros\.ask ", "help",
         why="asks a pipeline running on another host: test_two_hosts.py asks across two network namespaces"),
    Rule(r"^\.venv/bin/python -m snare_ros\.launcher \S", "help",
         why="the launcher split over two hosts: test_two_hosts.py starts it so in two network namespaces"),
    Rule(r"^benchmarks/two_hosts\.py ", "help", why="network namespaces; test_two_hosts.py runs the same set-up"),
    Rule(r"^benchmarks/soak\.py ", "help",
         why="kills and restarts nodes for minutes; test_grounder_faults.py runs the same faults"),
    Rule(r"^\.venv/bin/launch_pipeline --log-dir ", "pipeline", {"--log-dir": "{tmp}/logs"}),
    Rule(r"^\.venv/bin/python -m snare_ros\.launcher$", "help",
         why="the module .venv/bin/launch_pipeline runs, started and asked there"),
    Rule(r"^\.venv/bin/python scripts/check_pins\.py ", "exempt",
         why="minutes per Python: test_pins.py runs it for each Python the machine has"),
    Rule(r"^\.venv/bin/python -m snare_ros\.dataset\.simsnare --preset (medium|default) ", "help",
         why="15 minutes / hours of rendering: the tiny preset is their smallest size"),
    Rule(r"^\.venv/bin/python -m snare_ros\.dataset\.simsnare --preset tiny ", "run", {"--out": "{tiny}"}),
    Rule(r"^\.venv/bin/python -m snare_ros\.models\.training\.train .*--ship ", "help",
         why="an hour and it replaces the shipped model; test_models_pipeline.py runs the same CLI end to end "
             "on a synthetic SimSNARE"),
    Rule(r"^\.venv/bin/python -m snare_ros\.models\.training\.train --config config/models/snare\.yaml", "needs-data",
         why="real SNARE's feature files, placed under data/snare by hand"),
    Rule(r"^\.venv/bin/python -m snare_ros\.models\.training\.evaluate --config config/models/snare\.yaml",
         "needs-data",
         {"--leaderboard": "{tmp}/leaderboard"}, why="real SNARE's feature files, placed under data/snare by hand"),
    Rule(r"^\.venv/bin/python -m snare_ros\.models\.training\.train .*--report-only", "needs-data",
         why="a training run's results.json"),
    Rule(r"^benchmarks/sim_camera\.py ", "smaller", {"--seconds": "3", "--moves": "1"}),
    Rule(r"^benchmarks/segmentation\.py ", "smaller", {"--scenes": "2", "--procedural-scenes": "1"}),
    Rule(r"^benchmarks/models\.py ", "help",
         why="its smallest size trains on 4,000 synthetic records (3 minutes); test_models_heads.py trains the heads"),
    Rule(r"^benchmarks/simsnare_views\.py ", "smaller", {"--objects": "1"}),
    Rule(r"^(\.venv/bin/python )?benchmarks/simsnare_audit\.py ", "smaller", {"--records": "4", "--dataset": "{tiny}"}),
    Rule(r"^benchmarks/view_gap\.py ", "smaller", {"--episodes": "1", "--dataset": "{tiny}"}),
    Rule(r"^benchmarks/probes\.py ", "help",
         why="minutes of probes; test_probes.py runs it end to end on a tiny SimSNARE"),
    Rule(r"^(\.venv/bin/python )?benchmarks/episodes\.py ", "smaller",
         {"--episodes": "1", "--dataset": "{tiny}", "--baseline-checkpoint": "models/checkpoints/default.pt"}),
    Rule(r"^(\.venv/bin/python )?benchmarks/vantages\.py ", "smaller", {"--episodes": "1", "--dataset": "{tiny}"}),
    Rule(r"^(\.venv/bin/python )?benchmarks/checkpoints\.py .*written_expressions", "help",
         why="the written expressions name the medium preset's test objects, which the tiny dataset lacks; "
             "test_checkpoint_comparison.py checks the file and the records-file fold"),
    Rule(r"^(\.venv/bin/python )?benchmarks/checkpoints\.py (?!.*written_expressions)", "smaller",
         {"--baseline": "models/checkpoints/default.pt", "--dataset": "{tiny}", "--records": "20"}),
    Rule(r"^(\.venv/bin/python )?benchmarks/view_redraw\.py ", "smaller",
         {"--dataset": "{tiny}", "--heads": "lagor", "--out": "{tmp}/redraw"}),
    Rule(r"^\.venv/bin/python -m snare_ros\.models\.training\.robot_views (render|finetune) ", "help",
         why="minutes of the medium preset; test_robot_views.py renders and fine-tunes on a tiny SimSNARE"),
    Rule(r"^(\.venv/bin/python )?benchmarks/robot_views\.py ", "help",
         why="needs rendered robot crops; test_robot_views.py runs it on a tiny SimSNARE's"),
    Rule(r"^\.venv/bin/python -m snare_ros\.parameter_docs$", "run",
         why="writes nothing when the docs are current (test_readme_tables.py checks they are)"),
    Rule(r"^(\.venv/bin/python )?benchmarks/pipeline\.py ", "help",
         why="several real-time factors, minutes; test_timing.py covers its breakdown"),
]
COMMANDS = readme_commands(README.read_text())
FAILED = (GroundingResult.STATUS_ERROR, GroundingResult.STATUS_CANCELED, GroundingResult.STATUS_SHUTDOWN)


def rule_of(command: str) -> Rule:
    matching = [rule for rule in RULES if re.search(rule.pattern, command)]
    assert len(matching) == 1, f"README command {command!r} matches {len(matching)} rules: give it exactly one"
    return matching[0]


@pytest.fixture(scope="module")
def paths(tmp_path_factory) -> dict[str, str]:
    """{tiny}: the README's tiny SimSNARE (built once, by its own command), {tmp}: a scratch folder."""
    tmp = tmp_path_factory.mktemp("readme")
    tiny = tmp / "tiny"
    (command,) = [c for c in COMMANDS if "--preset tiny" in c]
    done = run(with_options(command, {"--out": str(tiny)}), timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    return {"tiny": str(tiny), "tmp": str(tmp)}


def test_the_readme_shows_commands_and_each_has_one_rule():
    assert len(COMMANDS) >= 15 and "./run.sh demo" in COMMANDS
    for command in COMMANDS:
        rule = rule_of(command)
        assert rule.kind != "exempt" or rule.why, command


def test_commands_are_read_from_blocks_and_inline_spans():
    text = ("```bash\n.venv/bin/python -m x --a 1 \\\n    --b 2   # a comment\n```\n"
            "Run `benchmarks/y.py --size 3` or see `snare_ros/` and `launch_pipeline`.\n")
    assert readme_commands(text) == [".venv/bin/python -m x --a 1 --b 2", "benchmarks/y.py --size 3"]


@pytest.mark.parametrize("command", COMMANDS)
def test_readme_command(command, paths, ros):
    rule = rule_of(command)
    options = {k: v.format(**paths) for k, v in rule.options.items()}
    if rule.kind == "exempt":
        pytest.skip(rule.why)
    if rule.kind in ("help", "smaller"):
        assert_help(command)
    if rule.kind == "smaller":
        done = run(with_options(command, options), timeout=300)
        assert done.returncode == 0, done.stderr[-2000:]
        figures = json.loads(done.stdout.strip().splitlines()[-1])
        assert isinstance(figures, dict) and figures
    elif rule.kind == "run":
        done = run(with_options(command, options), timeout=400)
        assert done.returncode == 0, done.stderr[-2000:]
        if "demo" in command:
            assert re.search(r"\n\d+/\d+ right", done.stdout), done.stdout
    elif rule.kind == "needs-data":
        done = run(with_options(command, options), timeout=300)
        assert done.returncode == 0 or re.search(r"(data/snare|results\.json)\S*", done.stderr), done.stderr[-2000:]
    elif rule.kind == "pipeline":
        check_pipeline(with_options(command, options))


def check_pipeline(words: list[str]) -> None:
    """Start the pipeline as the README does, ask it the README's expression on /snare/expression (what its
    `ros2 topic pub` line sends) and read the answer on /snare/referent; Ctrl-C stops it cleanly."""
    (publish,) = [c for c in COMMANDS if c.startswith("ros2 topic pub ")]
    topic, message = re.search(r"pub --once (\S+) std_msgs/String \{data: '([^']*)'\}", publish).groups()
    assert topic == "/snare/expression"
    launcher = subprocess.Popen(in_this_venv(words), cwd=ROOT, env=environment(), stdout=subprocess.PIPE,
                                stderr=subprocess.STDOUT, text=True)
    client = PipelineClient("readme_user")
    try:
        client.wait_ready(timeout=180)
        (result,) = client.ask_topic(message, timeout=120)
        assert result.received_expression == message
        assert result.status not in FAILED, result.message
    finally:
        client.close()
        launcher.send_signal(signal.SIGINT)
        out, _ = launcher.communicate(timeout=30)
    assert launcher.returncode == 0, out[-2000:]
    if "--log-dir" in words:
        logs = Path(words[words.index("--log-dir") + 1])
        assert {p.name for p in logs.glob("*.log")} == {"sim.log", "segmenter.log", "grounder.log"}
