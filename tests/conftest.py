import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
SHARED_DATA = ROOT.parent / "shared" / "data"


def run_twr(*args, timeout=120, env=None, cwd=ROOT):
    """Run the `twr` command the way a user does; returns the CompletedProcess (text)."""
    cmd = [sys.executable, "-m", "link", *map(str, args)]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, cwd=cwd,
                          env={**os.environ, "COLUMNS": "120", **(env or {})})


@pytest.fixture
def twr():
    return run_twr
