"""Install the package's data_files (ament index marker, package.xml, lib/dtwm_ros launchers)
into the running interpreter's prefix.

An editable install (``pip install -e .``, what the Makefile uses so tests see the working
tree) leaves setuptools' ``data_files`` out; a regular ``pip install .`` includes them. This
builds the regular wheel and copies its ``*.data/data/`` tree into ``sys.prefix`` exactly as pip
would, executable bits included.
"""

from __future__ import annotations

import os
import stat
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main() -> int:
    with tempfile.TemporaryDirectory() as tmp:
        subprocess.run(
            [sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "--no-build-isolation",
             "-w", tmp, str(ROOT)],
            check=True,
        )
        (wheel,) = Path(tmp).glob("dtwm_ros-*.whl")
        with zipfile.ZipFile(wheel) as zf:
            for info in zf.infolist():
                parts = info.filename.split("/")
                if len(parts) < 4 or not parts[0].endswith(".data") or parts[1] != "data":
                    continue
                target = Path(sys.prefix, *parts[2:])
                target.parent.mkdir(parents=True, exist_ok=True)
                target.write_bytes(zf.read(info))
                mode = (info.external_attr >> 16) & 0o777
                if mode & stat.S_IXUSR:
                    os.chmod(target, target.stat().st_mode | stat.S_IXUSR | stat.S_IXGRP | stat.S_IXOTH)
                print(f"installed {target.relative_to(sys.prefix)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
