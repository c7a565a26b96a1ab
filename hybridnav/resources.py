"""Where the shipped configs and worlds live, installed or in a checkout."""

from __future__ import annotations

from pathlib import Path
from typing import Literal

_PACKAGE = Path(__file__).resolve().parent


def data_dir(kind: Literal["conf", "worlds"]) -> Path:
    """The ``conf`` or ``worlds`` folder: inside the installed package, else the checkout's.

    A wheel carries both folders inside ``hybridnav/`` (hatchling ``force-include``); an
    editable install or a plain checkout finds them at the repository top level.
    """
    installed = _PACKAGE / kind
    if installed.is_dir():
        return installed
    return _PACKAGE.parent / kind
