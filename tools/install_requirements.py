"""Install requirement files into the running interpreter's environment: with uv when it is
there, configured from pip's own settings, else with pip.

Why: the venv's set-up is most of what a fresh ``make test`` spends before the first test.
Unpacking torch's CUDA build (5.5 GB with its nvidia-* wheels) took pip 107 s on two cores
(measured: a fresh venv, ``pip install --no-compile -r requirements-dev.txt``); ``uv pip
install`` unpacks the same wheels, from the same indexes, to the same package set (``pip
freeze`` identical) in 33 s. uv does not read pip's configuration (``pip.conf``, ``PIP_*``),
so this reads it with ``pip config list`` and passes each setting uv has an equal for:

- ``index-url``, ``extra-index-url``, ``find-links``, ``constraint``, ``no-index``,
  ``trusted-host`` -> the uv options of those names (``--allow-insecure-host`` for the last);
- ``cert`` -> ``SSL_CERT_FILE``; ``default-timeout`` -> ``UV_HTTP_TIMEOUT``;
- ``--index-strategy unsafe-best-match`` always: pip takes the best version across all its
  indexes, where uv's default takes the first index that has the package at all.

A setting that may change what gets installed and has no such equal here (``no-binary``,
``pre``, ``require-hashes``, a ``--user`` scheme, ...) makes this use pip, and so does
``DTWM_INSTALLER=pip`` or a missing uv. Settings of no effect on the result (``cache-dir``,
``disable-pip-version-check``, ``progress-bar``, ...) are not carried. Neither installer
compiles bytecode here (uv never does unasked; pip gets ``--no-compile``): the Makefile writes
it once, for the modules that are imported.

    python tools/install_requirements.py -r requirements-dev.txt
"""

from __future__ import annotations

import os
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

INSTALLER_ENV = "DTWM_INSTALLER"
"""``pip`` forces pip; anything else (or unset) uses uv when it can."""
CARRIED = {"index-url", "extra-index-url", "find-links", "constraint", "no-index",
           "trusted-host", "cert", "default-timeout"}
"""pip settings with a uv equal (see the module docstring)."""
HARMLESS = {"cache-dir", "no-cache-dir", "disable-pip-version-check", "progress-bar", "quiet",
            "verbose", "no-color", "no-input", "timeout", "retries", "root-user-action",
            "python-version-warning", "no-python-version-warning", "log"}
"""pip settings that do not change what gets installed; left behind."""
SCOPES = ("global", "install", ":env:")
"""``pip config list`` scopes that apply to ``pip install``, lowest priority first."""
_LINE = re.compile(r"^(?P<scope>[^.]*)\.(?P<key>[A-Za-z0-9_-]+)=(?P<value>.*)$")


def pip_settings(python: str = sys.executable) -> dict[str, str]:
    """pip's effective settings for ``pip install``, ``key -> value``: as pip orders them,
    ``[install]`` over ``[global]`` and the ``PIP_*`` variables (scope ``:env:``) over both, a
    later source replacing an earlier one whole, lists (``find-links``, ``extra-index-url``:
    whitespace-separated) included. Other commands' sections do not apply."""
    out = subprocess.run([python, "-m", "pip", "config", "list"], check=True,
                         capture_output=True, text=True).stdout
    found: dict[str, tuple[int, str]] = {}
    for line in out.splitlines():
        m = _LINE.match(line.strip())
        if not m or m["scope"] not in SCOPES:
            continue
        value = m["value"].strip()
        if len(value) >= 2 and value[0] == value[-1] and value[0] in "'\"":
            value = value[1:-1]
        key, rank = m["key"].replace("_", "-").lower(), SCOPES.index(m["scope"])
        if key not in found or rank >= found[key][0]:
            found[key] = (rank, value)
    return {key: value for key, (_, value) in found.items()}


def uv_command(settings: dict[str, str], python: str, args: list[str]
               ) -> tuple[list[str], dict[str, str]] | None:
    """The ``uv pip install`` line and environment for pip's ``settings``; None where a
    setting has no uv equal (then pip installs)."""
    uv = shutil.which("uv", path=str(Path(python).parent)) or shutil.which("uv")
    if uv is None or any(k not in CARRIED | HARMLESS for k in settings):
        return None
    cmd = [uv, "pip", "install", "--python", python, "--index-strategy", "unsafe-best-match"]
    env: dict[str, str] = {}
    for key, flag in (("index-url", "--index-url"), ("extra-index-url", "--extra-index-url"),
                      ("find-links", "--find-links"), ("constraint", "--constraint"),
                      ("trusted-host", "--allow-insecure-host")):
        cmd += [item for word in settings.get(key, "").split() for item in (flag, word)]
    if settings.get("no-index", "").lower() in ("1", "true", "yes", "on"):
        cmd.append("--no-index")
    if "cert" in settings:
        env["SSL_CERT_FILE"] = settings["cert"]
    if "default-timeout" in settings:
        env["UV_HTTP_TIMEOUT"] = str(int(float(settings["default-timeout"])))
    return cmd + args, env


def main(argv: list[str] | None = None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    python = sys.executable
    plan = None
    if os.environ.get(INSTALLER_ENV, "").strip().lower() != "pip":
        plan = uv_command(pip_settings(python), python, args)
    if plan is None:
        cmd, env = [python, "-m", "pip", "install", "--no-compile", *args], {}
    else:
        cmd, env = plan
    print(f"install_requirements: {shlex.join(cmd[:3] if plan else cmd[:4])} ...", flush=True)
    return subprocess.run(cmd, env={**os.environ, **env}).returncode


if __name__ == "__main__":
    sys.exit(main())
