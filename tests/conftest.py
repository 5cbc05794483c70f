"""Shared fixtures: the built-in robots, loaded once per test session (loading is cached anyway)."""

from __future__ import annotations

import pytest

import kinesynth as ks


@pytest.fixture(scope="session")
def robots() -> dict[str, ks.Robot]:
    """Every built-in robot by name."""
    return {name: ks.load_robot(name) for name in ks.list_robots()}
