"""Fixtures for the service tests: the real app, with its lifespan running; the bench scripts."""

from __future__ import annotations

import importlib.util
from collections.abc import Callable, Iterator
from pathlib import Path
from types import ModuleType

import pytest
from fastapi.testclient import TestClient

from smoothpath.service.app import create_app
from smoothpath.service.settings import Settings


@pytest.fixture(scope="session")
def settings() -> Settings:
    return Settings()  # defaults, independent of the caller's SMOOTHPATH_* environment


@pytest.fixture(scope="session")
def client(settings: Settings) -> Iterator[TestClient]:
    """One started app for the whole session (start-up warms the pose-table cache once).

    ``raise_server_exceptions=False``: a 500 must reach the test as the client would see it.
    """
    app = create_app(settings)
    with TestClient(app, raise_server_exceptions=False) as test_client:
        assert app.state.ready is True
        yield test_client


@pytest.fixture(scope="session")
def bench_script() -> Callable[[str], ModuleType]:
    """Load ``bench/<name>.py`` (not a package) as a module, once per name."""
    root = Path(__file__).resolve().parents[2]
    loaded: dict[str, ModuleType] = {}

    def load(name: str) -> ModuleType:
        if name not in loaded:
            spec = importlib.util.spec_from_file_location(f"smoothpath_bench_{name}", root / "bench" / f"{name}.py")
            assert spec is not None and spec.loader is not None
            module = importlib.util.module_from_spec(spec)
            spec.loader.exec_module(module)
            loaded[name] = module
        return loaded[name]

    return load
