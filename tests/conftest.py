"""Fixtures shared by the test modules."""

from __future__ import annotations

import pytest

from perfbox import compiled


@pytest.fixture
def kernel_choice(monkeypatch):
    """Undo a test's ``set_kernel`` with its other patches (the choice is process-wide)."""
    monkeypatch.setattr(compiled, "_chosen", compiled._chosen)
