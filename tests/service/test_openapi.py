"""The committed OpenAPI document is the app's, and documents every field."""

from __future__ import annotations

import json
from pathlib import Path

from smoothpath.service.app import create_app

OPENAPI_FILE = Path(__file__).resolve().parents[2] / "openapi" / "openapi.json"


def render() -> str:
    # Must match scripts/export_openapi.py (what `make openapi` writes).
    return json.dumps(create_app().openapi(), sort_keys=True, indent=2) + "\n"


def test_openapi_file_matches_the_app() -> None:
    assert OPENAPI_FILE.is_file(), "openapi/openapi.json is missing: run make openapi"
    committed = OPENAPI_FILE.read_text(encoding="utf-8")
    assert json.loads(committed) == create_app().openapi(), "openapi/openapi.json is out of date: run make openapi"
    assert committed == render(), "openapi/openapi.json is not formatted as make openapi writes it: run make openapi"


def test_export_script_writes_the_same_text(tmp_path: Path) -> None:
    import runpy
    import sys

    target = tmp_path / "openapi.json"
    argv = sys.argv
    sys.argv = ["export_openapi.py", str(target)]
    try:
        runpy.run_path(str(OPENAPI_FILE.parents[1] / "scripts" / "export_openapi.py"), run_name="__main__")
    except SystemExit as exc:
        assert not exc.code
    finally:
        sys.argv = argv
    assert target.read_text(encoding="utf-8") == render()


def test_every_schema_field_has_a_description() -> None:
    schemas = create_app().openapi()["components"]["schemas"]
    missing = [
        f"{name}.{field}"
        for name, schema in schemas.items()
        for field, spec in schema.get("properties", {}).items()
        if not spec.get("description")
    ]
    assert not missing, f"fields without a description: {missing}"


def test_profile_operation_documents_request_response_and_errors() -> None:
    operation = create_app().openapi()["paths"]["/profile"]["post"]
    assert operation["requestBody"]["content"]["application/json"]["schema"]["$ref"].endswith("/ProfileRequest")
    responses = operation["responses"]
    assert responses["200"]["content"]["application/json"]["schema"]["$ref"].endswith("/ProfileResponse")
    for status in ("422", "500", "503"):
        assert responses[status]["content"]["application/json"]["schema"]["$ref"].endswith("/ErrorResponse")
