"""smoothpath.client: a Python client of the smoothpath HTTP service (the ``smoothpath[client]`` extra, over httpx).

It talks to a service by URL only, local or remote, and imports nothing of the service or
the solver (tests/test_layers.py checks it)::

    from smoothpath.client import Client

    with Client("http://127.0.0.1:8000", api_key=None) as sp:
        plan = sp.plan(frame="wgs84", start=(47.3686, 8.5392, 45.0), goal=(47.3712, 8.5468, 120.0),
                       limits={"max_curvature": 0.05, "max_curvature_rate": 0.005})
        plan.samples.lat, plan.samples.lon, plan.samples.course   # numpy arrays

Every failure raises :class:`SmoothpathError` (``code``, ``field``, ``message``); see
:mod:`smoothpath.client.client` for time-outs, retries and batches,
:mod:`smoothpath.client.transport` and :mod:`smoothpath.client.async_transport` for the transports
they use for plain http:// services (a socket or asyncio streams, and httptools reading the
answers), docs/geographic.md for a mission end to end.
"""

from .client import (
    DEFAULT_URL,
    MAX_BATCH_BYTES,
    MAX_BATCH_ITEMS,
    RETRY_CODES,
    AsyncClient,
    Client,
    plan_body,
    profile_body,
)
from .errors import CLIENT_CODES, SmoothpathError
from .results import (
    Checks,
    Dubins,
    FamilyBranch,
    Frame,
    Guidance,
    PlanResult,
    PlanSamples,
    ProfileResult,
    ProfileSamples,
    Segment,
    Turn,
)

__all__ = [
    "AsyncClient",
    "CLIENT_CODES",
    "Checks",
    "Client",
    "DEFAULT_URL",
    "Dubins",
    "FamilyBranch",
    "Frame",
    "Guidance",
    "MAX_BATCH_BYTES",
    "MAX_BATCH_ITEMS",
    "PlanResult",
    "PlanSamples",
    "ProfileResult",
    "ProfileSamples",
    "RETRY_CODES",
    "Segment",
    "SmoothpathError",
    "Turn",
    "plan_body",
    "profile_body",
]
