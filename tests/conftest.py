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
