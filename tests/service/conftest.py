"""Fixtures for the service tests: the real app, with its lifespan running."""

from __future__ import annotations

from collections.abc import Iterator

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
