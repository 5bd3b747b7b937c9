"""The parameters' documentation, written from the schema: the README's table and the spelled-out config/ files.

    .venv/bin/python -m snare_ros.parameter_docs          # rewrite them from the nodes' config dataclasses
    .venv/bin/python -m snare_ros.parameter_docs --check  # exit 1 naming what is out of date (a test runs it)

The defaults live in the dataclasses only; these files are written from them, so they cannot drift apart.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from snare_ros.parameters import Entry, schema

ROOT = Path(__file__).resolve().parent.parent
BEGIN = "<!-- parameter table: written by python -m snare_ros.parameter_docs -->"
END = "<!-- end of the parameter table -->"


def parameter_files() -> dict[str, dict[str, tuple[type, ...]]]:
    """config/<name>.yaml -> the nodes whose parameters it holds -> their config dataclasses.

    sim.yaml holds the nodes of the `sim` executable (the camera and arm executables read it too).
    """
    from snare_ros.bringup import HOSTED_NODES
    from snare_ros.grounder_node import GrounderNode
    from snare_ros.segmenter_node import SegmenterNode

    files = {"sim": HOSTED_NODES["sim"], "segmenter": (SegmenterNode,), "grounder": (GrounderNode,)}
    return {name: {node.NAME: node.CONFIGS for node in nodes} for name, nodes in files.items()}


def entries(configs: Iterable[type]) -> list[Entry]:
    return [e for config in configs for e in schema(config)]


def shown_default(entry: Entry) -> str:
    return entry.spec.shown or yaml_value(entry.default)


def yaml_value(value: Any) -> str:
    """The value in YAML (JSON's spelling of strings, lists and numbers is YAML too)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    return json.dumps(list(value) if isinstance(value, tuple) else value)


def bounds(entry: Entry) -> str:
    spec = entry.spec
    if spec.minimum is None:
        return ""
    if isinstance(entry.default, int) and not isinstance(entry.default, bool):
        return f"[{int(spec.minimum)}, {int(spec.maximum)}]"
    return f"[{spec.minimum:g}, {spec.maximum:g}]"


def yaml_text(executable: str, nodes: dict[str, tuple[type, ...]]) -> str:
    lines = [f"# Parameters of the {', '.join(nodes)} node(s): their defaults, with range and whether they change",
             "# at run time. Written from the config dataclasses by `python -m snare_ros.parameter_docs`: edit a copy",
             "# (--params-file) or override one value (-p name:=value). Keys /**/<node> apply in any namespace."]
    for node, configs in nodes.items():
        lines += [f"/**/{node}:", "  ros__parameters:"]
        for entry in entries(configs):
            note = "; ".join(p for p in (bounds(entry), "run time" if entry.spec.runtime else "") if p)
            comment = f"{entry.spec.description}" + (f" ({note})" if note else "")
            if entry.spec.shown:  # a default that depends on the machine is not spelled out
                lines.append(f"    # {entry.name}: {entry.spec.shown}  # {comment}")
            else:
                lines.append(f"    {entry.name}: {yaml_value(entry.default)}  # {comment}")
    return "\n".join(lines) + "\n"


def markdown_table(files: dict[str, dict[str, tuple[type, ...]]]) -> str:
    rows = ["| node | parameter | default | range | at run time | meaning |", "|---|---|---|---|---|---|"]
    for nodes in files.values():
        for node, configs in nodes.items():
            rows += [f"| {node} | `{e.name}` | `{shown_default(e)}` | {bounds(e)} | "
                     f"{'yes' if e.spec.runtime else 'no'} | {e.spec.description} |" for e in entries(configs)]
    return "\n".join(rows)


def with_table(readme: str, table: str) -> str:
    """The README with its parameter table (between BEGIN and END) replaced; ValueError without the markers."""
    if BEGIN not in readme or END not in readme:
        raise ValueError(f"the README has no parameter table between {BEGIN!r} and {END!r}")
    head, rest = readme.split(BEGIN, 1)
    return f"{head}{BEGIN}\n{table}\n{END}{rest.split(END, 1)[1]}"


def written(root: Path = ROOT) -> dict[Path, str]:
    """Every file this module writes, with the text it should have."""
    files = parameter_files()
    texts = {root / "config" / f"{exe}.yaml": yaml_text(exe, nodes) for exe, nodes in files.items()}
    readme = root / "README.md"
    texts[readme] = with_table(readme.read_text(), markdown_table(files))
    return texts


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="only say which files are out of date (exit 1)")
    args = parser.parse_args(argv)
    texts = written()
    stale = [path for path, text in texts.items() if not path.exists() or path.read_text() != text]
    if args.check:
        for path in stale:
            print(f"{path.relative_to(ROOT)} is out of date: run python -m snare_ros.parameter_docs", file=sys.stderr)
        return 1 if stale else 0
    for path in stale:
        path.write_text(texts[path])
    print(f"wrote {len(stale)} file(s)" if stale else "up to date")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
