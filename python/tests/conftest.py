"""Shared helpers of the Python tests: the repository's paths and the CLI."""

import os
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
SCENARIOS = REPO / "scenarios"
DATA = Path(__file__).resolve().parent / "data"


def cli_path() -> Path:
    """The `wallfollow` binary: $WALLFOLLOW_BIN, else target/debug/wallfollow."""
    env = os.environ.get("WALLFOLLOW_BIN")
    path = Path(env) if env else REPO / "target" / "debug" / "wallfollow"
    if not path.exists():
        raise RuntimeError(f"no wallfollow binary at {path}: cargo build -p wallfollow-cli, or set WALLFOLLOW_BIN")
    return path


def cli(*args: str) -> subprocess.CompletedProcess:
    """Runs `wallfollow ARGS` in the repository; returns the finished process."""
    return subprocess.run([str(cli_path()), *args], cwd=REPO, capture_output=True, text=True)


@pytest.fixture(autouse=True)
def in_repo(monkeypatch):
    """Tests run in the repository's root, as the CLI examples do."""
    monkeypatch.chdir(REPO)
