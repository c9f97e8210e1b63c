import os
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PAPER = ROOT / "examples" / "paper"


@pytest.fixture
def paper_dir() -> Path:
    return PAPER


def set_field(data, path, value):
    """Set ``data[path[0]][path[1]]...`` to ``value`` in place (``KeyError``: delete that field)."""
    *keys, last = path
    for k in keys:
        data = data[k]
    if value is KeyError:
        del data[last]
    else:
        data[last] = value


@pytest.fixture(scope="session")
def chromium() -> str:
    """Debian's Chromium for the browser tests, installed with apt when missing and allowed (CI runs
    as root on a clean machine)."""
    path = shutil.which("chromium")
    if path is None and hasattr(os, "geteuid") and os.geteuid() == 0 and shutil.which("apt-get"):
        env = {**os.environ, "DEBIAN_FRONTEND": "noninteractive"}
        subprocess.run(["apt-get", "update", "-qq"], check=True, env=env, capture_output=True)
        subprocess.run(["apt-get", "install", "-y", "-qq", "chromium"], check=True, env=env, capture_output=True)
        path = shutil.which("chromium")
    if path is None:
        pytest.fail("the browser tests need Debian's chromium: apt-get install chromium")
    return path
