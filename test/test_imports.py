"""The import direction is a rule, checked by parsing the imports (lazy ones too) of every .py file in the tree.

sim/ and models/ install as snare_ros.sim and snare_ros.models, so nothing imports a top-level `sim` or `models`;
what the nodes run never imports the training subpackage; snare_ros.constants imports nothing of the project,
so that the sim, the dataset and the models can share it; and no modules, nor the sim, dataset and model
packages, import each other in a cycle.
"""

from __future__ import annotations

import ast
import os
from collections.abc import Iterator
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PACKAGE_FOLDERS = {"snare_ros": "snare_ros", "sim": "snare_ros.sim", "models": "snare_ros.models"}
IGNORED_FOLDERS = {".venv", "build", "install", "log", "data", "outputs"}  # top level, as in .gitignore
TRAINING = "snare_ros.models.training"
LAYERED = ("snare_ros.sim", "snare_ros.dataset", "snare_ros.models", TRAINING)


def python_files(root: Path) -> Iterator[Path]:
    for folder, subfolders, names in os.walk(root):
        top = Path(folder) == root
        subfolders[:] = [s for s in subfolders if not s.startswith((".", "__")) and not (top and s in IGNORED_FOLDERS)]
        yield from (Path(folder) / n for n in names if n.endswith(".py"))


def module_name(root: Path, path: Path) -> str | None:
    """The installed name of a package file (models/heads.py: snare_ros.models.heads); None outside the package."""
    parts = path.relative_to(root).with_suffix("").parts
    if parts[0] not in PACKAGE_FOLDERS:
        return None
    parts = (*PACKAGE_FOLDERS[parts[0]].split("."), *parts[1:])
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imported_names(path: Path, module: str | None) -> set[str]:
    """Every module name an import statement of the file names: `from a import b` gives a and a.b."""
    names = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            names |= {alias.name for alias in node.names}
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                package = module.split(".") if path.name == "__init__.py" else module.split(".")[:-1]
                base = ".".join(package[:len(package) - node.level + 1] + ([node.module] if node.module else []))
            names |= {base} | {f"{base}.{alias.name}" for alias in node.names}
    return names


def project_imports(root: Path) -> tuple[dict[Path, set[str]], dict[str, set[str]]]:
    """(every file's imported names, package module -> the package modules it imports, its own parents left out:
    Python imports a module's parents before it anyway)."""
    by_file = {path: imported_names(path, module_name(root, path)) for path in python_files(root)}
    modules = {module_name(root, path): path for path in by_file if module_name(root, path)}
    graph = {module: {name for name in by_file[path] if name in modules and name != module
                      and not module.startswith(name + ".")}
             for module, path in modules.items()}
    return by_file, graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one node (Tarjan's algorithm)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    found: list[list[str]] = []

    def visit(node: str) -> None:
        index[node] = low[node] = len(index)
        stack.append(node)
        for target in graph.get(node, ()):
            if target not in index:
                visit(target)
                low[node] = min(low[node], low[target])
            elif target in stack:
                low[node] = min(low[node], index[target])
        if low[node] == index[node]:
            component = stack[stack.index(node):]
            del stack[stack.index(node):]
            if len(component) > 1:
                found.append(sorted(component))

    for node in sorted(graph):
        if node not in index:
            visit(node)
    return found


def package_of(module: str) -> str:
    """The layered package a module belongs to (training apart from the runtime models), else the module itself."""
    return next((p for p in sorted(LAYERED, key=len, reverse=True) if module == p or module.startswith(p + ".")),
                module)


def package_graph(graph: dict[str, set[str]]) -> dict[str, set[str]]:
    packages: dict[str, set[str]] = {}
    for module, targets in graph.items():
        packages.setdefault(package_of(module), set()).update(package_of(t) for t in targets)
    return {package: targets - {package} for package, targets in packages.items()}


def layering_problems(root: Path) -> list[str]:
    by_file, graph = project_imports(root)
    problems = [f"{path.relative_to(root)} imports top-level {name!r}" for path, names in sorted(by_file.items())
                for name in sorted(names) if name.split(".")[0] in ("sim", "models")
                and not any(name.startswith(other + ".") for other in names)]
    problems += [f"{module} imports {name}" for module, names in sorted(graph.items())
                 if package_of(module) != TRAINING for name in sorted(names) if package_of(name) == TRAINING]
    problems += [f"snare_ros.constants imports {name}" for name in sorted(graph.get("snare_ros.constants", ()))]
    problems += [f"modules import each other in a cycle: {cycle}" for cycle in cycles(graph)]
    problems += [f"packages import each other in a cycle: {cycle}" for cycle in cycles(package_graph(graph))
                 if set(cycle) & set(LAYERED)]
    return problems


def test_the_tree_keeps_the_import_rules():
    by_file, graph = project_imports(ROOT)
    assert ROOT / "test" / "test_imports.py" in by_file and {"snare_ros.sim.world", TRAINING} <= graph.keys()
    assert layering_problems(ROOT) == []


def write_tree(root: Path, files: dict[str, str]) -> Path:
    for name, text in files.items():
        (root / name).parent.mkdir(parents=True, exist_ok=True)
        (root / name).write_text(text)
    return root


def test_each_rule_is_found_when_broken(tmp_path):
    root = write_tree(tmp_path, {
        "snare_ros/__init__.py": "", "snare_ros/constants.py": "from snare_ros.sim import world\n",
        "snare_ros/grounder_node.py": "def main():\n    from snare_ros.models.training.train import main\n",
        "snare_ros/dataset/__init__.py": "", "snare_ros/dataset/simsnare.py": "from snare_ros.sim.objects import x\n",
        "sim/__init__.py": "", "sim/objects.py": "x = 1\n",
        "sim/world.py": "from . import objects\n\ndef spawn():\n    from snare_ros.dataset import simsnare\n",
        "models/__init__.py": "", "models/heads.py": "from .training import train\n",
        "models/training/__init__.py": "", "models/training/train.py": "from ..heads import x\n",
        "test/test_x.py": "import models.heads\nfrom sim import world\n", ".venv/lib/models.py": "import models\n"})
    assert layering_problems(root) == [
        "test/test_x.py imports top-level 'models.heads'", "test/test_x.py imports top-level 'sim'",
        "snare_ros.grounder_node imports snare_ros.models.training.train",
        "snare_ros.models.heads imports snare_ros.models.training",
        "snare_ros.models.heads imports snare_ros.models.training.train",
        "snare_ros.constants imports snare_ros.sim", "snare_ros.constants imports snare_ros.sim.world",
        "modules import each other in a cycle: ['snare_ros.models.heads', 'snare_ros.models.training.train']",
        "packages import each other in a cycle: ['snare_ros.dataset', 'snare_ros.sim']",
        "packages import each other in a cycle: ['snare_ros.models', 'snare_ros.models.training']"]
