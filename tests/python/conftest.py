import subprocess
import sys

import pytest


@pytest.fixture
def run_cli():
    """Runs `python -m closerange ARGS` and returns the CompletedProcess (text)."""

    def run(*args: str, timeout: float = 600) -> subprocess.CompletedProcess:
        return subprocess.run(
            [sys.executable, "-m", "closerange", *map(str, args)],
            capture_output=True,
            text=True,
            timeout=timeout,
            stdin=subprocess.DEVNULL,
        )

    return run
