"""The pins resolve from the package registry alone on every Python the README names (scripts/check_pins.py).

Each resolution reads metadata only (about a minute, a few hundred MB at most: pybullet's sdist on 3.12), so a
pin that exists for one Python or on one machine is caught without a 3 GB install.
"""

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
CHECK = ROOT / "scripts" / "check_pins.py"
sys.path.insert(0, str(CHECK.parent))
from check_pins import find_python  # noqa: E402

pytestmark = pytest.mark.integration


def check_pins(*args: str) -> tuple[int, str, dict]:
    done = subprocess.run([sys.executable, str(CHECK), *args], capture_output=True, text=True, timeout=600)
    return done.returncode, done.stdout, json.loads(done.stdout.splitlines()[-1])


@pytest.mark.parametrize("version", ["3.10", "3.11", "3.12"])
def test_the_pins_resolve_from_the_registry(version):
    if find_python(version) is None:
        pytest.skip(f"no Python {version} on this machine (looked on PATH and in pyenv)")
    code, out, results = check_pins(version)
    assert code == 0, out
    (result,) = results.values()
    assert result["python"].startswith(version + ".")
    assert result["versions"]["torch"] == "2.13.0"
    assert result["versions"]["ros-jazzy-rclpy"] == "7.1.6"


def test_a_build_only_on_this_machines_disk_is_caught(tmp_path):
    """The torch build in this machine's find-links folder is not on the registry: the check must not see it."""
    requirements = tmp_path / "requirements.txt"
    requirements.write_text("torch==2.13.0+cpu\n")
    (tmp_path / "constraints.txt").write_text("")
    version = "{}.{}".format(*sys.version_info)
    code, out, results = check_pins(version, "-r", str(requirements), "-c", str(tmp_path / "constraints.txt"))
    assert code == 1
    (result,) = results.values()
    assert "No matching distribution found for torch==2.13.0+cpu" in result["error"]
