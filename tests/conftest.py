from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PAPER = ROOT / "examples" / "paper"


@pytest.fixture
def paper_dir() -> Path:
    return PAPER
