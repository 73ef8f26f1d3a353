"""The set-up's deb-src entry comes from the machine's own apt sources (workflows/deb_src_entry.sh)."""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

import pytest
from conftest import ROOT

SCRIPT = ROOT / "workflows" / "deb_src_entry.sh"


def entry(tmp_path: Path, files: dict[str, str]) -> subprocess.CompletedProcess:
    for name, text in files.items():
        path = tmp_path / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    (tmp_path / "sources.list.d").mkdir(exist_ok=True)
    return subprocess.run(["bash", str(SCRIPT)], check=False, capture_output=True, text=True,
                          timeout=30,
                          env={**os.environ, "APT_DIR": str(tmp_path)})


def test_a_mirror_in_deb822_sources_is_reused_with_its_keyring(tmp_path):
    out = entry(tmp_path, {"sources.list.d/debian.sources": (
        "Types: deb\n# a comment\nURIs: http://mirror.example/debian\n"
        "Suites: bookworm bookworm-updates\nComponents: main contrib\n"
        "Signed-By: /usr/share/keyrings/debian-archive-keyring.gpg\n\n"
        "Types: deb\nURIs: http://mirror.example/debian-security\nSuites: bookworm-security\n"
        "Components: main\n")})
    assert out.returncode == 0, out.stderr
    assert out.stdout.splitlines() == [
        "Types: deb-src", "URIs: http://mirror.example/debian", "Suites: bookworm",
        "Components: main", "Signed-By: /usr/share/keyrings/debian-archive-keyring.gpg"]


def test_a_one_line_source_with_options_is_reused(tmp_path):
    out = entry(tmp_path, {"sources.list": (
        "deb [arch=amd64 signed-by=/etc/apt/k.gpg] http://proxy.local:3142/debian bookworm main\n")})
    assert out.returncode == 0, out.stderr
    assert "URIs: http://proxy.local:3142/debian" in out.stdout
    assert "Signed-By: /etc/apt/k.gpg" in out.stdout


def test_nothing_is_added_when_the_machine_has_a_deb_src_entry(tmp_path):
    out = entry(tmp_path, {"sources.list": "deb http://a/debian bookworm main\n"
                                           "deb-src http://a/debian bookworm main\n"})
    assert out.returncode == 0 and out.stdout == ""


@pytest.mark.parametrize("text", ["deb http://a/debian bullseye main\n",
                                  "deb http://a/debian bookworm contrib\n"])
def test_no_bookworm_main_source_is_an_error_that_says_so(tmp_path, text):
    out = entry(tmp_path, {"sources.list": text})
    assert out.returncode == 1 and out.stdout == ""
    assert "no 'deb' source for bookworm main" in out.stderr
