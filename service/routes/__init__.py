"""HTTP routes: :mod:`.health` (liveness, readiness) and :mod:`.profile` (POST /profile)."""

from . import health, profile

__all__ = ["health", "profile"]
