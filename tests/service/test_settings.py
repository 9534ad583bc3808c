"""Settings from SMOOTHPATH_* environment variables."""

from __future__ import annotations

import os
import subprocess
import sys

import orjson
import pytest

from smoothpath.service.settings import SETTING_NAMES, Settings, SettingsError, WarmShape, unknown_variables


def test_defaults() -> None:
    settings = Settings.from_env({})
    assert settings == Settings()
    assert (settings.host, settings.port, settings.workers) == ("127.0.0.1", 8000, 1)
    assert settings.max_samples == 100_000
    assert settings.pose_table_cache_size == 32
    assert (settings.max_body_bytes, settings.max_waypoints, settings.solve_budget_s) == (4 * 1024 * 1024, 50, 10.0)
    assert (settings.max_in_flight, settings.max_concurrent_routes) == (64, 2)
    assert settings.warm == WarmShape(max_curvature=1.0, max_curvature_rate=None, max_curvature_accel=None, c="auto")


def test_environment_overrides() -> None:
    settings = Settings.from_env(
        {
            "SMOOTHPATH_HOST": "0.0.0.0",
            "SMOOTHPATH_PORT": "9001",
            "SMOOTHPATH_WORKERS": "4",
            "SMOOTHPATH_LOG_LEVEL": "WARNING",
            "SMOOTHPATH_MAX_SAMPLES": "5000",
            "SMOOTHPATH_POSE_TABLE_CACHE_SIZE": "8",
            "SMOOTHPATH_WARM_MAX_CURVATURE": "0.5",
            "SMOOTHPATH_WARM_MAX_CURVATURE_RATE": "0.25",
            "SMOOTHPATH_WARM_MAX_CURVATURE_ACCEL": "",
            "SMOOTHPATH_WARM_C": "2.5",
            "SMOOTHPATH_MAX_BODY_BYTES": "65536",
            "SMOOTHPATH_MAX_WAYPOINTS": "0",
            "SMOOTHPATH_SOLVE_BUDGET_S": "2.5",
            "SMOOTHPATH_MAX_IN_FLIGHT": "3",
            "SMOOTHPATH_MAX_CONCURRENT_ROUTES": "1",
            "UNRELATED": "x",
        }
    )
    assert (settings.host, settings.port, settings.workers, settings.log_level) == ("0.0.0.0", 9001, 4, "warning")
    assert (settings.max_samples, settings.pose_table_cache_size) == (5000, 8)
    assert settings.warm == WarmShape(0.5, 0.25, None, 2.5)
    assert (settings.max_body_bytes, settings.max_waypoints, settings.solve_budget_s) == (65536, 0, 2.5)
    assert (settings.max_in_flight, settings.max_concurrent_routes) == (3, 1)


@pytest.mark.parametrize(
    ("name", "value"),
    [
        ("SMOOTHPATH_PORT", "http"),
        ("SMOOTHPATH_PORT", "0"),
        ("SMOOTHPATH_PORT", "70000"),
        ("SMOOTHPATH_WORKERS", "0"),
        ("SMOOTHPATH_MAX_SAMPLES", "-5"),
        ("SMOOTHPATH_POSE_TABLE_CACHE_SIZE", "1.5"),
        ("SMOOTHPATH_LOG_LEVEL", "loud"),
        ("SMOOTHPATH_WARM_MAX_CURVATURE", "0"),
        ("SMOOTHPATH_WARM_MAX_CURVATURE", "nan"),
        ("SMOOTHPATH_WARM_MAX_CURVATURE_RATE", "-1"),
        ("SMOOTHPATH_WARM_MAX_CURVATURE_ACCEL", "inf"),
        ("SMOOTHPATH_WARM_C", "11"),
        ("SMOOTHPATH_WARM_C", "sharp"),
        ("SMOOTHPATH_MAX_BODY_BYTES", "100"),
        ("SMOOTHPATH_MAX_WAYPOINTS", "1001"),
        ("SMOOTHPATH_SOLVE_BUDGET_S", "0"),
        ("SMOOTHPATH_SOLVE_BUDGET_S", "nan"),
        ("SMOOTHPATH_SOLVE_BUDGET_S", "7200"),
        ("SMOOTHPATH_MAX_IN_FLIGHT", "0"),
        ("SMOOTHPATH_MAX_CONCURRENT_ROUTES", "0"),
    ],
)
def test_bad_values_name_the_variable(name: str, value: str) -> None:
    with pytest.raises(SettingsError, match=name):
        Settings.from_env({name: value})


def test_settings_are_frozen() -> None:
    with pytest.raises(AttributeError):
        Settings().port = 1  # type: ignore[misc]


def test_python_m_service_refuses_a_bad_setting() -> None:
    result = subprocess.run(
        [sys.executable, "-m", "smoothpath.service"],
        env={**os.environ, "SMOOTHPATH_PORT": "not-a-port"},
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert result.returncode == 2
    assert "SMOOTHPATH_PORT" in result.stderr


def test_service_logs_go_through_uvicorns_handler() -> None:
    from smoothpath.service.__main__ import log_config

    config = log_config("warning")
    assert config["loggers"]["smoothpath"] == {"handlers": ["default"], "level": "WARNING", "propagate": False}
    assert "default" in config["handlers"]


def test_python_m_service_serves_with_httptools_and_uvloop() -> None:
    # both are dependencies of the project (pyproject.toml); h11/asyncio only where they cannot be installed
    import httptools  # noqa: F401
    import uvloop  # noqa: F401

    from smoothpath.service.__main__ import server_implementation

    assert server_implementation() == {"http": "httptools", "loop": "uvloop"}


@pytest.mark.parametrize(
    "field, name, default, good, bad",
    [
        ("plan_threads", "SMOOTHPATH_PLAN_THREADS", 1, {"3": 3, "0": 0}, ("-1", "65", "two")),
        (
            "plan_inline_samples",
            "SMOOTHPATH_PLAN_INLINE_SAMPLES",
            1000,
            {"0": 0, "5000": 5000},
            ("-1", "100001", "many"),
        ),
        ("malloc_threshold_mb", "SMOOTHPATH_MALLOC_THRESHOLD_MB", 32, {"0": 0, "8": 8}, ("-1", "33", "lots")),
        ("stream_piece_kb", "SMOOTHPATH_STREAM_PIECE_KB", 2048, {"0": 0, "64": 64}, ("-1", "1048577", "big")),
    ],
)
def test_integer_settings(field, name, default, good, bad) -> None:
    assert getattr(Settings(), field) == default
    for text, value in good.items():
        assert getattr(Settings.from_env({name: text}), field) == value
    for text in bad:
        with pytest.raises(SettingsError, match=name):
            Settings.from_env({name: text})


@pytest.mark.parametrize(
    "field, name",
    [
        ("fast_path", "SMOOTHPATH_FAST_PATH"),
        ("gc_pause", "SMOOTHPATH_GC_PAUSE"),
    ],
)
def test_switches_of_the_special_paths(field, name) -> None:
    assert getattr(Settings(), field) is True
    for text in ("0", "off", "False", "no"):
        assert getattr(Settings.from_env({name: text}), field) is False
    for text in ("1", "on", "TRUE", "yes", ""):
        assert getattr(Settings.from_env({name: text}), field) is True
    for text in ("2", "enabled", "nope"):
        with pytest.raises(SettingsError, match=name):
            Settings.from_env({name: text})


def test_the_fast_path_is_left_out_when_switched_off() -> None:
    from smoothpath.service.app import create_app
    from smoothpath.service.fastpath import PlanFastPath

    def middlewares(settings: Settings) -> set[type]:
        return {m.cls for m in create_app(settings).user_middleware}

    assert PlanFastPath in middlewares(Settings())
    assert PlanFastPath not in middlewares(Settings(fast_path=False))


@pytest.mark.parametrize("pause", [True, False])
def test_the_collector_pause_of_a_batch_follows_its_setting(pause, monkeypatch) -> None:
    import gc

    from fastapi.testclient import TestClient

    from smoothpath.service.app import create_app
    from smoothpath.service.routes import batch as route

    seen: list[bool] = []
    plan_items = route._plan_items  # inside the route's pause, on both paths (the body decoded or parsed)

    def spy(*args, **kwargs):
        seen.append(gc.isenabled())
        return plan_items(*args, **kwargs)

    monkeypatch.setattr(route, "_plan_items", spy)
    item = {
        "start": {"x": 10.0, "y": 0.0, "heading": 0.5},
        "goal": {"x": 0.0, "y": 10.0, "heading": 1.0},
        "limits": {"max_curvature": 1.0},
    }
    with TestClient(create_app(Settings(gc_pause=pause))) as client:
        assert gc.isenabled()
        for fast_path in ("application/json", "application/json; charset=utf-8"):  # the fast path, FastAPI's
            r = client.post("/plan/batch", content=orjson.dumps({"items": [item]}), headers={"content-type": fast_path})
            assert r.status_code == 200 and r.json()["errors"] == 0, r.text
        assert gc.isenabled()
    assert seen == [not pause, not pause]


# ------------------------------------------------------------------ names: API keys set empty, unknown variables


@pytest.mark.parametrize("value", ["", " ", ",", " , ,"])
def test_api_keys_set_to_no_key_are_refused_not_turned_off(value: str) -> None:
    """A deployment whose secret came out empty must not serve without authentication."""
    with pytest.raises(SettingsError, match="SMOOTHPATH_API_KEYS is set but holds no key"):
        Settings.from_env({"SMOOTHPATH_API_KEYS": value})
    assert Settings.from_env({}).api_keys == ()  # unset: no authentication, as documented


def test_unknown_variables_are_listed_with_the_setting_they_resemble() -> None:
    env = {
        "SMOOTHPATH_MAX_SAMPLE": "10",  # misspelt
        "SMOOTHPATH_APIKEYS": "x" * 20,
        "SMOOTHPATH_SOMETHING_ELSE": "1",
        "SMOOTHPATH_PORT": "9000",  # a setting
        "OTHER_MAX_SAMPLES": "1",  # not ours
    }
    assert unknown_variables(env) == [
        ("SMOOTHPATH_APIKEYS", "SMOOTHPATH_API_KEYS"),
        ("SMOOTHPATH_MAX_SAMPLE", "SMOOTHPATH_MAX_SAMPLES"),
        ("SMOOTHPATH_SOMETHING_ELSE", None),
    ]
    assert unknown_variables({f"SMOOTHPATH_{name}": "" for name in SETTING_NAMES}) == []


def test_every_setting_name_is_read_and_documented() -> None:
    """SETTING_NAMES is what from_env reads (a bad or changed value of each one shows), and the
    tables of settings.py's docstring and docs/operations.md list exactly those names."""
    import re
    from pathlib import Path

    import smoothpath.service.settings as module

    default = Settings.from_env({})
    for name in SETTING_NAMES:
        try:
            changed = Settings.from_env({f"SMOOTHPATH_{name}": "not a value #"})
        except SettingsError as exc:
            assert f"SMOOTHPATH_{name}" in str(exc), (name, exc)
        else:
            assert changed != default, name
    listed = set(re.findall(r"^SMOOTHPATH_([A-Z0-9_]+) ", module.__doc__ or "", re.M))
    assert listed == set(SETTING_NAMES)
    docs = Path(__file__).resolve().parents[2] / "docs" / "operations.md"
    section = docs.read_text().split("## Configuration", 1)[1].split("\n## ", 1)[0]
    assert set(re.findall(r"^\| `SMOOTHPATH_([A-Z0-9_]+)` \|", section, re.M)) == set(SETTING_NAMES)


def test_the_app_warns_of_unknown_variables_when_it_reads_the_environment(monkeypatch, caplog) -> None:
    from smoothpath.service.app import create_app

    monkeypatch.setenv("SMOOTHPATH_MAX_SAMPLE", "10")
    with caplog.at_level("WARNING", logger="smoothpath.service"):
        create_app()
    warned = [r.getMessage() for r in caplog.records if "SMOOTHPATH_MAX_SAMPLE" in r.getMessage()]
    assert len(warned) == 1 and "did you mean SMOOTHPATH_MAX_SAMPLES?" in warned[0], warned
    caplog.clear()
    with caplog.at_level("WARNING", logger="smoothpath.service"):
        create_app(Settings())  # settings given: the environment is not read
    assert not [r for r in caplog.records if "SMOOTHPATH_MAX_SAMPLE" in r.getMessage()]
