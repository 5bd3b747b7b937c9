"""Resolve requirements.txt + constraints.txt for other Pythons from the package registry alone, installing nothing.

A pin that exists for one Python only (a wheel built for 3.11 alone) or on one machine only (a local build in
a find-links folder) fails here in a minute instead of halfway through a 3 GB install. For each Python it makes
a throwaway venv with a known pip and runs `pip install --dry-run --report` with pip's own configuration
ignored (no find-links, extra indexes or caps from pip.conf files or PIP_* variables). Wheel metadata
comes from the index (PEP 658) or, where the index does not serve it, by HTTP range requests (pip's
fast-deps), so the CUDA build of torch and its nvidia-* wheels are not downloaded; sdists are (pybullet on
3.12: 80 MB) because pip must build their metadata.

    python scripts/check_pins.py 3.10 3.12          # versions (found on PATH or in pyenv) or interpreter paths

Prints one line per Python, then the results as one JSON object on the last line; exits 1 if any failed.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PIP = "pip==26.3.1"  # fixed so that the check's resolver (and its fast-deps option) does not change under it
PYPI = "https://pypi.org/simple"


@dataclass
class Resolution:
    python: str
    ok: bool
    seconds: float
    versions: dict[str, str] = field(default_factory=dict)
    sdists: list[str] = field(default_factory=list)
    error: str = ""


def find_python(version: str) -> Path | None:
    """An interpreter of version ("3.12"), or version itself when it is a path: on PATH, then in pyenv."""
    if os.sep in version:
        return Path(version) if Path(version).exists() else None
    pyenv = Path(os.environ.get("PYENV_ROOT", Path.home() / ".pyenv")) / "versions"
    candidates = [shutil.which(f"python{version}")] + sorted(pyenv.glob(f"{version}.*/bin/python{version}"))
    for candidate in filter(None, candidates):
        if python_version(Path(candidate)) == version:
            return Path(candidate)
    return None


def python_version(python: Path) -> str | None:
    """major.minor of an interpreter, None if it does not run (a pyenv shim of an inactive version)."""
    query = [str(python), "-c", "import sys; print('{}.{}'.format(*sys.version_info))"]
    done = subprocess.run(query, capture_output=True, text=True)
    return done.stdout.strip() if done.returncode == 0 else None


def resolve(python: Path, requirements: Path, constraints: Path, index_url: str = PYPI) -> Resolution:
    """What pip would install from requirements + constraints on python, from index_url alone."""
    start = time.monotonic()
    with tempfile.TemporaryDirectory(prefix="check_pins_") as tmp:
        venv = Path(tmp) / "venv"
        subprocess.run([str(python), "-m", "venv", str(venv)], check=True)
        pip = [str(venv / "bin" / "python"), "-m", "pip"]
        env = registry_only_env()
        subprocess.run(pip + ["install", "-q", "--index-url", index_url, PIP], check=True, env=env)
        report = Path(tmp) / "report.json"
        done = subprocess.run(
            pip + ["install", "--index-url", index_url, "--dry-run", "--ignore-installed",
                   "--use-feature=fast-deps", "--report", str(report),
                   "-r", str(requirements), "-c", str(constraints)],
            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env)
        full_version = subprocess.run([str(venv / "bin" / "python"), "-c", "import platform; "
                                       "print(platform.python_version())"], capture_output=True, text=True)
        result = Resolution(full_version.stdout.strip(), done.returncode == 0, 0.0)
        if result.ok:
            installs = json.loads(report.read_text())["install"]
            result.versions = {i["metadata"]["name"].lower(): i["metadata"]["version"] for i in installs}
            result.sdists = sorted(i["metadata"]["name"] for i in installs
                                   if not i["download_info"]["url"].endswith(".whl"))
        else:
            result.error = pip_error(done.stdout)
    result.seconds = round(time.monotonic() - start, 1)
    return result


def registry_only_env() -> dict[str, str]:
    """The environment without pip's settings; PIP_CONFIG_FILE=/dev/null makes pip read no pip.conf at all
    (--isolated still reads the machine-wide ones)."""
    env = {k: v for k, v in os.environ.items() if not k.startswith("PIP_")}
    return {**env, "PIP_CONFIG_FILE": os.devnull, "PIP_DISABLE_PIP_VERSION_CHECK": "1"}


def pip_error(output: str) -> str:
    """pip's explanation of a failed resolution, without the log of what it collected before."""
    lines = output.splitlines()
    first = next((i for i, line in enumerate(lines) if line.startswith(("ERROR:", "Ignored the following"))), 0)
    return "\n".join(lines[first:])


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("pythons", nargs="+", help="Python versions (3.10) or interpreter paths")
    parser.add_argument("-r", "--requirements", type=Path, default=ROOT / "requirements.txt")
    parser.add_argument("-c", "--constraints", type=Path, default=ROOT / "constraints.txt")
    parser.add_argument("--index-url", default=PYPI, help=f"the registry (default {PYPI})")
    args = parser.parse_args(argv)
    results = {}
    for version in args.pythons:
        python = find_python(version)
        if python is None:
            parser.error(f"no Python {version} found (looked on PATH and in pyenv)")
        result = resolve(python, args.requirements, args.constraints, args.index_url)
        results[result.python] = asdict(result)
        status = (f"{len(result.versions)} packages, sdists: {', '.join(result.sdists) or 'none'}"
                  if result.ok else f"FAILED\n{result.error}")
        print(f"Python {result.python}: {status} ({result.seconds} s)", flush=True)
    print(json.dumps(results))
    return 0 if all(r["ok"] for r in results.values()) else 1


if __name__ == "__main__":
    sys.exit(main())
