"""Shared paths and helpers of telesync's Python tests."""

import json
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[3]
MODELS = ROOT / "models"


@pytest.fixture(scope="session")
def telesync_model():
    """Runs `telesync model ARGS...` (the Rust command) and returns its JSON."""

    def call(*args):
        out = subprocess.run(
            ["cargo", "run", "--quiet", "-p", "telesync-cli", "--", "model", *args],
            cwd=ROOT,
            check=True,
            capture_output=True,
            text=True,
            timeout=900,
        )
        return json.loads(out.stdout)

    return call
