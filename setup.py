"""dtwm_ros: one ament_python package, several import packages.

The design card fixes the source folders (model/, msg_adapters/, bags/, ...); their import
names carry a ``dtwm_`` prefix so they cannot collide with other installed distributions
(``model`` or ``bags`` are far too generic to own in site-packages):

    dtwm_ros/      -> dtwm_ros           ROS 2 nodes and the ``dtwm`` CLI (wiring only)
    data/          -> dtwm_data          EgoTouch reader, channels, skeletons, clips, splits, synth
    model/         -> dtwm_model         DTWM on the Wan2.2 backbone (pure torch)
    msg_adapters/  -> dtwm_msg_adapters  message <-> numpy functions
    bags/          -> dtwm_bags          rosbag2 conversion and replay scheduling
    evaluation/    -> dtwm_eval          the paper's metrics, statistics and tables

The ROS executables are installed twice over on purpose: colcon writes the console scripts into
``lib/dtwm_ros`` through setup.cfg; a pip/venv install gets small launchers in
``<prefix>/lib/dtwm_ros`` from ``data_files`` so ``ros2 run`` resolution works there too.
"""

import os

from setuptools import find_packages, setup

PACKAGE = "dtwm_ros"
FOLDERS = {
    "dtwm_ros": "dtwm_ros",
    "dtwm_data": "data",
    "dtwm_model": "model",
    "dtwm_msg_adapters": "msg_adapters",
    "dtwm_bags": "bags",
    "dtwm_eval": "evaluation",
}
EXECUTABLES = {
    "predictor": "dtwm_ros.predictor_node:main",
    "replay": "dtwm_ros.replay_node:main",
    "planner_listener": "dtwm_ros.planner_listener:main",
    "foxglove_bridge": "dtwm_ros.foxglove_bridge:main",  # needs requirements-foxglove.txt
}


def _packages():
    found = []
    for name, folder in FOLDERS.items():
        found.append(name)
        found += [f"{name}.{sub}" for sub in find_packages(folder)]
    return found


def _package_dir():
    """Only the renamed folders: an identity entry ('dtwm_ros' -> 'dtwm_ros') is what setuptools
    assumes anyway, and colcon's ``--symlink-install`` refuses a package_dir value that is also
    a key ("The package_dir contains a mapping from 'dtwm_ros' to 'dtwm_ros' ...")."""
    dirs = {}
    for name, folder in FOLDERS.items():
        if name == folder:
            continue
        dirs[name] = folder
        for sub in find_packages(folder):
            dirs[f"{name}.{sub}"] = os.path.join(folder, *sub.split("."))
    return dirs


def _glob(folder, suffixes):
    if not os.path.isdir(folder):
        return []
    return sorted(
        os.path.join(folder, f) for f in os.listdir(folder) if f.endswith(suffixes)
    )


setup(
    name=PACKAGE,
    version="0.1.0",
    packages=_packages(),
    package_dir=_package_dir(),
    package_data={
        "dtwm_data": ["maps/*.json", "tiers/*.json"],
        "dtwm_model": ["default/*"],
        "dtwm_ros": ["config/*.yaml"],
    },
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", _glob("config", (".yaml", ".xml"))),
        (f"share/{PACKAGE}/launch", _glob("launch", (".launch.py",))),
        (f"lib/{PACKAGE}", [os.path.join("scripts", exe) for exe in EXECUTABLES]),
    ],
    install_requires=["setuptools"],
    zip_safe=False,
    maintainer="dtwm_ros developers",
    maintainer_email="dtwm@example.org",
    description="Dexterous Tactile World Model for ROS 2",
    license="Apache-2.0",
    python_requires=">=3.10",
    entry_points={
        "console_scripts": [f"{exe}={target}" for exe, target in EXECUTABLES.items()]
        + ["dtwm=dtwm_ros.cli:console"],
    },
)
