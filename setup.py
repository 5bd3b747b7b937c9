"""ament_python package snare_ros.

The top-level folders sim/ and models/ install as snare_ros.sim and snare_ros.models, so that
no generic top-level module name (sim, models) lands in site-packages.
"""

import runpy
from glob import glob
from pathlib import Path

from setuptools import setup

PACKAGE = "snare_ros"
MAPPED = {f"{PACKAGE}.sim": "sim", f"{PACKAGE}.models": "models"}
# The executables, as the launcher starts them too (the file imports nothing, so it reads before installing).
ENTRY_POINTS = runpy.run_path(str(Path(__file__).resolve().parent / PACKAGE / "executables.py"))["ENTRY_POINTS"]


def packages() -> list[str]:
    """The snare_ros package tree, mapped folders included."""
    from setuptools import find_packages

    found = [PACKAGE] + [f"{PACKAGE}.{p}" for p in find_packages(PACKAGE)]
    for name, folder in MAPPED.items():
        found += [name] + [f"{name}.{p}" for p in find_packages(folder)]
    return found


setup(
    name=PACKAGE,
    version="0.1.0",
    packages=packages(),
    package_dir={PACKAGE: PACKAGE, **MAPPED},
    package_data={f"{PACKAGE}.models": ["checkpoints/*.pt", "checkpoints/*.json", "*.md"]},
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", [f for f in glob("config/*") if Path(f).is_file()]),
        (f"share/{PACKAGE}/config/scenes", glob("config/scenes/*.json")),
        (f"share/{PACKAGE}/config/models", glob("config/models/*")),
        (f"share/{PACKAGE}/launch", glob("launch/*.py")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="snare_ros maintainers",
    maintainer_email="maintainers@snare-ros.dev",
    description="Tabletop referent selection (SNARE / LaGOR) as ROS 2 Jazzy nodes.",
    license="MIT",
    entry_points={
        "console_scripts": [f"{exe} = {target}" for exe, target in ENTRY_POINTS.items()],
    },
)
