"""tools/install_requirements.py: uv gets pip's configuration, setting by setting, and pip
installs whenever a setting has no uv equal."""

from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
_spec = importlib.util.spec_from_file_location("install_requirements",
                                               ROOT / "tools" / "install_requirements.py")
installer = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(installer)


def _fake_uv(tmp_path):
    """A venv-like bin/ with a python link and an ``uv`` that prints its argv."""
    bindir = tmp_path / "bin"
    bindir.mkdir()
    (bindir / "python").symlink_to(sys.executable)
    uv = bindir / "uv"
    uv.write_text("#!/bin/sh\necho uv \"$@\"\n")
    uv.chmod(0o755)
    return str(bindir / "python")


def test_each_pip_setting_maps_to_its_uv_option(tmp_path):
    python = _fake_uv(tmp_path)
    settings = {"index-url": "https://b/simple",
                "extra-index-url": "file:///x/simple file:///y/simple",
                "find-links": "/wheels", "constraint": "/c.txt", "cert": "/ca.pem",
                "default-timeout": "180", "disable-pip-version-check": "1"}
    cmd, env = installer.uv_command(settings, python, ["-r", "req.txt"])
    assert cmd[0] == str(tmp_path / "bin" / "uv") and cmd[1:5] == ["pip", "install", "--python",
                                                                   python]
    line = " ".join(cmd)
    assert "--index-strategy unsafe-best-match" in line
    assert "--index-url https://b/simple" in line
    assert "--extra-index-url file:///x/simple --extra-index-url file:///y/simple" in line
    assert "--find-links /wheels" in line and "--constraint /c.txt" in line
    assert cmd[-2:] == ["-r", "req.txt"]
    assert env == {"SSL_CERT_FILE": "/ca.pem", "UV_HTTP_TIMEOUT": "180"}


def test_a_setting_without_a_uv_equal_leaves_it_to_pip(tmp_path):
    python = _fake_uv(tmp_path)
    for key in ("no-binary", "pre", "require-hashes", "user"):
        assert installer.uv_command({key: "1"}, python, []) is None, key
    assert installer.uv_command({"no-index": "true"}, python, [])[0][-1] == "--no-index"


def test_pip_settings_reads_files_and_environment(tmp_path, monkeypatch):
    conf = tmp_path / "pip.conf"
    conf.write_text("[global]\nextra-index-url = file:///x/simple\nfind-links = /w1\n"
                    "no-binary = :all:\n[install]\nno-binary = :none:\n[wheel]\npre = 1\n")
    for key in [k for k in os.environ if k.startswith("PIP_")]:
        monkeypatch.delenv(key)
    monkeypatch.setenv("PIP_CONFIG_FILE", str(conf))
    monkeypatch.setenv("PIP_FIND_LINKS", "/w2")
    settings = installer.pip_settings()  # a real `pip config list`, in the environment above
    assert settings["extra-index-url"] == "file:///x/simple"
    assert settings["find-links"] == "/w2"  # the environment replaces the file, as in pip
    assert settings["no-binary"] == ":none:"  # [install] over [global]
    assert "pre" not in settings  # another command's section


def test_dtwm_installer_pip_uses_pip_without_asking_uv(tmp_path, monkeypatch):
    calls = []
    monkeypatch.setenv(installer.INSTALLER_ENV, "pip")
    monkeypatch.setattr(installer, "pip_settings", lambda *a: calls.append("settings") or {})
    monkeypatch.setattr(installer.subprocess, "run",
                        lambda cmd, env: calls.append(cmd) or subprocess.CompletedProcess(cmd, 0))
    assert installer.main(["-r", "req.txt"]) == 0
    assert calls == [[sys.executable, "-m", "pip", "install", "--no-compile", "-r", "req.txt"]]
