"""Contract fuzzing: schemathesis against the committed openapi/openapi.json and the ASGI app.

Every operation of the committed document gets generated requests -- valid ones
and ones that break the schema on purpose -- sent to the real app (its lifespan
run once).  Each answer must be no 5xx, have a status the document lists, the
content type it gives, a body valid against its schema (the one error shape
included), and schema-invalid requests must be refused with a 4xx.  Valid
requests may still be a 422: the schema cannot say which limits are feasible
(a goal 1e6 turning radii away, samples over max_samples), so positive data
is accepted as 2xx or 422.

``SMOOTHPATH_FUZZ_EXAMPLES`` cases at most per operation and generation mode
(default 25, what ``make test`` runs); ``make fuzz`` runs many more.  The seed
is fixed (``SMOOTHPATH_FUZZ_SEED``) so that ``make test`` is reproducible.
"""

from __future__ import annotations

import collections
import json
import os
from pathlib import Path

import pytest
import schemathesis
from hypothesis import HealthCheck, settings
from schemathesis.specs.openapi.checks import negative_data_rejection

from smoothpath.service.app import create_app
from smoothpath.service.settings import Settings

ROOT = Path(__file__).resolve().parents[2]
OPENAPI_FILE = ROOT / "openapi" / "openapi.json"
EXAMPLES = int(os.environ.get("SMOOTHPATH_FUZZ_EXAMPLES", "25"))
SEED = int(os.environ.get("SMOOTHPATH_FUZZ_SEED", "20240613"))
REPORT = os.environ.get("SMOOTHPATH_FUZZ_REPORT")  # a JSON file for the case counts (make fuzz)

CONFIG = schemathesis.Config.from_dict(
    {
        "seed": SEED,
        "generation": {"mode": "all", "max-examples": EXAMPLES},
        "phases": {"stateful": {"enabled": False}},
        # A body valid by the schema can still be over a server cap: 422 over a counted cap (samples,
        # obstacles, items ...), 413 over SMOOTHPATH_MAX_BODY_BYTES (e.g. 10 000 generated obstacles).
        # A schema-invalid body over that size (more obstacles than the schema's maxItems, say) is
        # refused by its size first: 413, beside schemathesis' default refusals.
        "checks": {
            "positive_data_acceptance": {"expected-statuses": ["2XX", "413", "422"]},
            "negative_data_rejection": {
                "expected-statuses": [
                    "400",
                    "401",
                    "403",
                    "404",
                    "405",
                    "406",
                    "409",
                    "413",
                    "415",
                    "422",
                    "428",
                    "429",
                    "5XX",
                ]
            },
        },
    }
)
SCHEMA = schemathesis.openapi.from_path(OPENAPI_FILE, config=CONFIG)
# The app as deployed, except that routes are kept short (a route costs up to ~0.2 s per via
# point) so that the run stays within its time; every other limit has its default.
SCHEMA.app = create_app(Settings(max_waypoints=4))

CASES: collections.Counter[str] = collections.Counter()
STATUSES: collections.Counter[str] = collections.Counter()


@pytest.fixture(scope="module", autouse=True)
def _report_counts(request: pytest.FixtureRequest):
    yield
    total = sum(CASES.values())
    line = (
        f"fuzz: {total} cases over {len(CASES)} operations ({EXAMPLES} per operation and mode, seed {SEED}); "
        + ", ".join(f"{op} {n}" for op, n in sorted(CASES.items()))
    )
    reporter = request.config.pluginmanager.get_plugin("terminalreporter")
    capture = request.config.pluginmanager.get_plugin("capturemanager")
    if reporter is not None and capture is not None:
        with capture.global_and_fixture_disabled():
            reporter.write_line("\n" + line)
    if REPORT:
        Path(REPORT).write_text(
            json.dumps(
                {"examples": EXAMPLES, "seed": SEED, "total": total, "cases": dict(CASES), "statuses": dict(STATUSES)},
                indent=2,
            )
            + "\n"
        )


def _negative(case) -> bool:
    meta = case.meta
    return meta is not None and meta.generation.mode.is_negative


@SCHEMA.parametrize()
@settings(deadline=None, suppress_health_check=list(HealthCheck), database=None)
def test_every_operation_keeps_its_contract(case) -> None:
    if case.operation.label == "POST /plan/batch" and _negative(case):
        # By design a bad *item* never fails the batch: it is a 200 whose result at that index is
        # the item's error. So a schema-invalid batch is refused either as a whole (4xx) or item
        # by item, and then at least one result must be an error.
        response = case.call()
        case.validate_response(response, excluded_checks=[negative_data_rejection])
        if response.status_code == 200:
            errors = response.json()["errors"]  # a count (list format) or the list (columnar)
            assert (len(errors) if isinstance(errors, list) else errors) >= 1, (case.body, response.text)
    else:
        response = case.call_and_validate()
    CASES[case.operation.label] += 1
    STATUSES[f"{case.operation.label} {response.status_code}"] += 1
    assert response.status_code < 500, response.text
    text = response.text
    assert "Traceback" not in text and 'File "' not in text
