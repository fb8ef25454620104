"""Small helpers shared by several test modules."""

from __future__ import annotations

import importlib
from pathlib import Path
from types import ModuleType

import pytest
from stable_baselines3.common.callbacks import BaseCallback

#: the repository's scripts/ folder (not a package)
SCRIPTS = Path(__file__).resolve().parent.parent / "scripts"


def script_module(monkeypatch: pytest.MonkeyPatch, name: str) -> ModuleType:
    """Import ``scripts/<name>.py`` as a module (scripts/ goes on sys.path for the test only)."""
    monkeypatch.syspath_prepend(str(SCRIPTS))
    return importlib.import_module(name)


class Actions(BaseCallback):
    """Records every action sent to the (first) environment."""

    def __init__(self) -> None:
        super().__init__()
        self.actions: list[int] = []

    def _on_step(self) -> bool:
        self.actions.append(int(self.locals["actions"][0]))
        return True
