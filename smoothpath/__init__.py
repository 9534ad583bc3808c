"""smoothpath: smooth, curvature-tunable reference paths for Dubins vehicles.

The installed distribution has one top-level import name, ``smoothpath``:

* ``smoothpath.core`` (the repository's ``core/``): the solver, numpy and scipy only;
* ``smoothpath.service`` (``service/``): the FastAPI application over it;
* ``smoothpath.client`` (``client/``): a Python client of the HTTP service (the ``client`` extra);
* ``smoothpath.cli``: the ``smoothpath`` console script (``smoothpath serve``).

Importing ``smoothpath`` imports neither the solver nor the web stack.
"""

__version__ = "0.1.0"  # keep equal to [project].version in pyproject.toml (tested)

__all__ = ["__version__"]
