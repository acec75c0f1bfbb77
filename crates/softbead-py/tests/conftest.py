"""Shared set-up of the Python module's tests: a tiny case, the `softbead`
program to compare with, and a scratch working directory per test."""

import os
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[3]

#: The default case on the tiny coarse mesh of the library's driver tests
#: (crates/softbead/tests/common/mod.rs, `tiny_case`): h 0.5 / 1.5.
TINY = {"mesh.size_particle": 0.5, "mesh.size_far": 1.5}


@pytest.fixture
def tiny():
    """The tiny case, 10 steps of 0.04 (strain 0.4)."""
    return dict(TINY, **{"run.strain": 0.4})


@pytest.fixture(autouse=True)
def scratch_dir(tmp_path, monkeypatch):
    """Each test runs in its own empty working directory."""
    monkeypatch.chdir(tmp_path)
    return tmp_path


@pytest.fixture(scope="session")
def softbead_bin():
    """The `softbead` program of this checkout (release build), built if missing."""
    target = Path(os.environ.get("CARGO_TARGET_DIR", REPO / "target"))
    binary = target / "release" / "softbead"
    if not binary.exists():
        subprocess.run(
            ["cargo", "build", "--release", "-q", "-p", "softbead-cli"], cwd=REPO, check=True
        )
    return str(binary)


def sets(settings):
    """A settings dict as the program's `--set` arguments."""
    out = []
    for key, value in settings.items():
        out += ["--set", f"{key}={value}"]
    return out
