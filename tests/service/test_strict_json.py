"""The strict JSON response class: orjson, numpy-native, never NaN/Infinity."""

from __future__ import annotations

import json

import numpy as np
import pytest

from smoothpath.service.responses import NonFiniteOutputError, StrictJSONResponse, check_finite, dumps


def test_numpy_arrays_and_scalars_serialise_natively() -> None:
    content = {
        "a": np.array([0.0, 0.5, 1.0]),
        "b": np.arange(3, dtype=np.int64),
        "c": [np.float64(1.5), np.float32(0.25)],
        "d": None,
        "e": "text",
    }
    assert json.loads(dumps(content)) == {
        "a": [0.0, 0.5, 1.0],
        "b": [0, 1, 2],
        "c": [1.5, 0.25],
        "d": None,
        "e": "text",
    }


def test_non_contiguous_arrays_are_serialised_correctly() -> None:
    matrix = np.arange(12, dtype=float).reshape(3, 4)
    assert json.loads(dumps({"column": matrix[:, 1], "reversed": matrix[0, ::-1]})) == {
        "column": [1.0, 5.0, 9.0],
        "reversed": [3.0, 2.0, 1.0, 0.0],
    }


@pytest.mark.parametrize(
    ("content", "where"),
    [
        ({"x": float("nan")}, "$.x"),
        ({"x": [1.0, float("inf")]}, "$.x[1]"),
        ({"samples": {"y": np.array([0.0, 1.0, -np.inf])}}, "$.samples.y[2]"),
        ({"m": np.array([[0.0, np.nan]])}, "$.m[0, 1]"),
        ({"s": np.float32("nan")}, "$.s"),
        ((1.0, np.float64("inf")), "$[1]"),
    ],
)
def test_non_finite_values_are_refused_with_their_location(content: object, where: str) -> None:
    with pytest.raises(NonFiniteOutputError) as caught:
        dumps(content)
    assert caught.value.where == where
    with pytest.raises(NonFiniteOutputError):
        StrictJSONResponse(content)


def test_check_finite_does_not_mutate_its_input() -> None:
    strided = np.arange(6, dtype=float)[::2]
    content = {"a": strided, "b": [strided]}
    checked = check_finite(content)
    assert content["a"] is strided and content["b"][0] is strided
    assert checked["a"].flags.c_contiguous and checked["b"][0].flags.c_contiguous


def test_response_media_type_and_body() -> None:
    response = StrictJSONResponse({"status": "ok"}, status_code=201)
    assert response.status_code == 201
    assert response.media_type == "application/json"
    assert response.body == b'{"status":"ok"}'


@pytest.mark.parametrize(
    ("content", "where"),
    [
        ({"a": np.array([np.inf, -np.inf])}, "$.a[0]"),
        ({"a": np.array([1e300, np.nan, -1e300])}, "$.a[1]"),
        ({"a": np.zeros(100_001, dtype=np.float32), "b": np.array([0.0, -np.inf], dtype=np.float32)}, "$.b[1]"),
        ({"m": np.array([[0.0, 1.0], [np.inf, 2.0]])}, "$.m[1, 0]"),
        ({"deep": [{"k": None}, ({"v": [1, "x", True, np.float64(-np.inf)]},)]}, "$.deep[1][0].v[3]"),
        ({"n": np.arange(5), "after": [0.5, 1e308, float("-inf")]}, "$.after[2]"),
    ],
)
def test_every_non_finite_value_is_found_wherever_it_is(content: object, where: str) -> None:
    with pytest.raises(NonFiniteOutputError) as caught:
        check_finite(content)
    assert caught.value.where == where


def test_finite_values_near_the_float_range_are_not_refused() -> None:
    # squares that overflow, sums that would: still finite, still answered exactly
    content = {"a": np.array([1e200, -1e300, 1.7e308]), "m": np.full((2, 2), -1.7e308), "x": 1.7e308}
    assert json.loads(dumps(content)) == {"a": [1e200, -1e300, 1.7e308], "m": [[-1.7e308] * 2] * 2, "x": 1.7e308}
    assert check_finite(content) is content
