"""What the world-file tests share: a bad file's one-line error."""

from __future__ import annotations

from pathlib import Path

import pytest

from hybridnav.errors import HybridNavError
from hybridnav.world.files import load_world


def error_of(path: Path) -> str:
    """The one line loading ``path`` fails with; it names the file first."""
    with pytest.raises(HybridNavError) as info:
        load_world(path)
    message = str(info.value)
    assert "\n" not in message
    assert message.startswith(f"{path}: ")
    return message
