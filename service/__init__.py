"""smoothpath HTTP service: a thin FastAPI layer over the ``core`` solver.

Only :mod:`core.errors` is imported at module level; the solver modules
(``core.shapes.tuning``, ``core.geometry.pose_table``, ``core.profiles``, ``core.geometry.path``) are
imported when the application starts and when a request is served, so the API
contract (schemas, OpenAPI document) can be built without the solver.
"""

__version__ = "0.1.0"  # keep equal to [project].version in pyproject.toml (tested)

__all__ = ["__version__"]
