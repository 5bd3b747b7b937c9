"""The README's reference tables match the code: the parameter table and config files, the layout table."""

from __future__ import annotations

import importlib.util
import re
from pathlib import Path

import pytest
import yaml

from snare_ros import parameter_docs
from snare_ros.parameters import check_values

ROOT = Path(__file__).resolve().parent.parent
README = (ROOT / "README.md").read_text()
SKIPPED_DIRS = {".venv", "build", "install", "log", "outputs", "data", "test", ".git"}


def section(title: str) -> str:
    return README.split(f"\n## {title}\n", 1)[1].split("\n## ", 1)[0]


def layout_rows() -> list[tuple[list[str], str, str]]:
    """(folders, what, imported as) of each row of the Layout table."""
    rows = []
    for line in section("Layout").splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) == 3 and cells[0].startswith("`"):
            rows.append((re.findall(r"`([^`]+)`", cells[0]), cells[1], cells[2].strip("`")))
    return rows


def test_the_parameter_table_and_config_files_are_written_from_the_schema():
    stale = [str(path.relative_to(ROOT)) for path, text in parameter_docs.written().items()
             if path.read_text() != text]
    assert not stale, f"out of date: {stale}; run .venv/bin/python -m snare_ros.parameter_docs"


@pytest.mark.parametrize("executable", sorted(parameter_docs.parameter_files()))
def test_every_config_file_names_only_declared_parameters_with_valid_values(executable):
    nodes = parameter_docs.parameter_files()[executable]
    for key, section_ in yaml.safe_load((ROOT / "config" / f"{executable}.yaml").read_text()).items():
        node = key.removeprefix("/**/")
        assert node in nodes, f"config/{executable}.yaml: {node} is not a node of the {executable} executable"
        assert check_values(nodes[node], section_["ros__parameters"]) == []


def test_every_folder_in_the_layout_table_exists_and_imports_from_there():
    for folders, _what, imported_as in layout_rows():
        for folder in folders:
            assert (ROOT / folder).is_dir(), f"the README's layout names {folder}, which is not there"
        if (ROOT / folders[0] / "__init__.py").exists():  # a Python package of the tree (snare_msgs is generated)
            spec = importlib.util.find_spec(imported_as)
            assert spec is not None and Path(spec.origin).parent == (ROOT / folders[0]).resolve(), imported_as


def test_every_package_folder_is_in_the_layout_table():
    """A package has its own row, or its parent's row names it (`robots/` in the snare_ros/ row)."""
    rows = layout_rows()
    listed = {f.rstrip("/") for folders, _, _ in rows for f in folders}
    named = {f"{f.rstrip('/')}/{sub.rstrip('/')}" for folders, what, _ in rows for f in folders
             for sub in re.findall(r"`([a-z_]+/)`", what)}
    packages = {str(init.parent.relative_to(ROOT)) for pattern in ("*/__init__.py", "*/*/__init__.py")
                for init in ROOT.glob(pattern)}
    packages = {p for p in packages if p.split("/")[0] not in SKIPPED_DIRS}
    assert sorted(packages - listed - named) == []
