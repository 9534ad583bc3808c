"""``Client`` and ``AsyncClient``: the smoothpath HTTP API from Python, over httpx.

Both speak to a service by its URL only (they import nothing of the service or the solver):
requests are built from keyword arguments or a dict, answers become typed results with numpy
arrays (:mod:`smoothpath.client.results`), and every failure is one
:class:`~smoothpath.client.errors.SmoothpathError` with the service's ``code``, ``field`` and
``message``.

* The API key (the service's SMOOTHPATH_API_KEYS) is sent as ``X-API-Key``.
* ``plan`` asks for the answer with its sample and guidance columns as raw float64 after a JSON
  head (``Accept: application/vnd.smoothpath.binary-columns``, then the base64 representation,
  then JSON, so a server that knows neither answers JSON; ``columns="base64"`` or ``"json"`` asks
  for those): the same numbers to the bit, without a decimal number to parse (``PlanResult.raw``
  then holds each column as its bytes, or its base64 string).
* ``timeout`` (s) bounds each attempt; a time-out is ``SmoothpathError(code="timeout")``.
* A 503 ``busy``, ``over_budget`` or ``not_ready``, and a connection refused or dropped, are tried
  again up to ``retries`` times: after the answer's ``Retry-After`` when it has one, else after an
  exponential backoff (``backoff`` * 2^attempt, at most ``max_backoff``, with jitter).
* :meth:`Client.plan_batch` splits a list longer than the server's item cap (``max_batch_items``,
  10 000 as the service's MAX_BATCH_ITEMS), or whose body would be larger than the server's body
  limit (``max_batch_bytes``, 4 MiB as the service's default max_body_bytes), into several requests,
  keeps the order, and reports progress to a callback ``progress(done, total)`` (or a bar on stderr
  with ``progress=True``); with ``compress_batches=True`` it sends each body gzip-compressed (for a
  slow uplink: a 10 000-item body is 3-4 times smaller, for about 30 ms of CPU).
"""

from __future__ import annotations

import asyncio
import email.utils
import gzip
import numbers
import random
import sys
import time
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from typing import Any, Literal

import numpy as np

try:
    import httpx
except ImportError as exc:  # pragma: no cover - the extra is missing
    raise ImportError("smoothpath.client needs httpx: pip install 'smoothpath[client]'") from exc

try:
    import orjson

    def _dumps(obj: Any) -> bytes:
        return orjson.dumps(obj, option=orjson.OPT_SERIALIZE_NUMPY)

    _loads: Callable[[bytes | str], Any] = orjson.loads
except ImportError:  # pragma: no cover - orjson is a dependency of the distribution, but the client needs none
    import json

    def _dumps(obj: Any) -> bytes:
        return json.dumps(obj, default=lambda o: o.tolist() if hasattr(o, "tolist") else float(o)).encode()

    _loads = json.loads

from .async_transport import AsyncHTTPClientTransport
from .errors import SmoothpathError
from .results import PlanResult, ProfileResult, binary_answer, plan_result, profile_result
from .transport import Answer, Headers, HTTPClientTransport, decode_content, request_head, usable_for

__all__ = ["AsyncClient", "Client", "DEFAULT_URL", "MAX_BATCH_BYTES", "MAX_BATCH_ITEMS", "RETRY_CODES"]

DEFAULT_URL = "http://127.0.0.1:8000"
#: The server's cap on the items of one /plan/batch (service/batch_schemas.py MAX_BATCH_ITEMS; a test
#: keeps the two equal).
MAX_BATCH_ITEMS = 10_000
#: The server's default limit on a request body (service/settings.py max_body_bytes,
#: SMOOTHPATH_MAX_BODY_BYTES; a test keeps the two equal): a /plan/batch body above it is answered 413.
MAX_BATCH_BYTES = 4 * 1024 * 1024
#: 503 codes worth another try.
RETRY_CODES = frozenset({"busy", "over_budget", "not_ready"})
_JSON = {"content-type": "application/json", "accept": "application/json"}
_GEOJSON = {"content-type": "application/json", "accept": "application/geo+json"}
#: /plan/batch answers of 64 KiB or more come gzipped when asked (service/compression.py): about
#: 7 times fewer bytes for a list answer, which pays on links below about 100 MB/s.
_BATCH = {"content-type": "application/json", "accept": "application/json", "accept-encoding": "gzip"}
#: The same with the body gzip-compressed (``compress_batches=True``; the service inflates it,
#: service/body_format.py): 3-4 times fewer bytes to upload, which pays on links below about 40 MB/s.
_BATCH_GZIP = {**_BATCH, "content-encoding": "gzip"}
#: zlib's level for a compressed batch body: 1, the fastest (level 6 saves a tenth more bytes for
#: twice the CPU; docs/batch.md#compressed-requests).
BATCH_GZIP_LEVEL = 1
#: The /plan answer with its sample and guidance columns as raw float64 after a JSON head, or as
#: base64 float64 (the service's service/binary_columns.py and service/base64_columns.py
#: MEDIA_TYPE; a test keeps them equal): the same numbers to the bit, read in a fraction of the time
#: decimal numbers take (bench/client_overhead.py). JSON from a server that knows neither.
BINARY_MEDIA_TYPE = "application/vnd.smoothpath.binary-columns"
BASE64_MEDIA_TYPE = "application/vnd.smoothpath.base64+json"
#: The headers of a /plan by the ``columns`` argument of the clients.
_PLAN_HEADERS = {
    "binary": {
        "content-type": "application/json",
        "accept": f"{BINARY_MEDIA_TYPE}, {BASE64_MEDIA_TYPE};q=0.9, application/json;q=0.8",
    },
    "base64": {"content-type": "application/json", "accept": f"{BASE64_MEDIA_TYPE}, application/json;q=0.9"},
    "json": {"content-type": "application/json", "accept": "application/json"},
}

#: The ``columns`` argument of the clients: how /plan's sample and guidance columns come.
Columns = Literal["binary", "base64", "json"]
ProgressFn = Callable[[int, int], None]
#: An answer as the clients read it: httpx's, or HTTPClientTransport.exchange's lighter one.
Reply = httpx.Response | Answer


# ------------------------------------------------------------------------ request bodies --
def _numbers(value: Any, keys: tuple[str, ...]) -> Any:
    """A pose or point given as numbers (a tuple, a list, a 1-D numpy array) as its object; anything
    else, numbers of another count included, as it is (the service then names the field)."""
    if type(value) is dict or isinstance(value, (Mapping, str, bytes)):
        return value
    if isinstance(value, np.ndarray):
        if value.ndim != 1:
            return value
        value = value.tolist()
    elif not isinstance(value, Sequence):
        return value
    if len(value) != len(keys):
        return value
    try:
        return dict(zip(keys, [float(v) for v in value]))
    except (TypeError, ValueError):  # not numbers
        return value


def _pose(value: Any, geo: bool) -> Any:
    return _numbers(value, ("lat", "lon", "course") if geo else ("x", "y", "heading"))


def _point(value: Any, geo: bool) -> Any:
    return _numbers(value, ("lat", "lon") if geo else ("x", "y"))


def _is_number(value: Any) -> bool:
    """A real number (numpy's included), not a bool."""
    kind = type(value)
    if kind is float or kind is int:
        return True
    if value is None or kind is dict or kind is bool:  # (the common cases without the ABC's check)
        return False
    return isinstance(value, numbers.Real) and not isinstance(value, np.bool_)


def _is_count(value: Any) -> bool:
    """An integer (numpy's included), not a bool."""
    kind = type(value)
    if kind is int:
        return True
    if value is None or kind is dict or kind is bool:
        return False
    return isinstance(value, numbers.Integral) and not isinstance(value, np.bool_)


def plan_body(request: Mapping[str, Any] | None = None, **fields: Any) -> dict[str, Any]:
    """A /plan body from a dict and/or keyword arguments (``start``, ``goal``, ``limits``, ``waypoints``,
    ``frame``, ...). Poses may be tuples, lists or numpy arrays of numbers: (x, y, heading) in the
    local frame, (lat, lon, course) with ``frame="wgs84"``; via points (x, y) or (lat, lon), in a
    list, any other iterable (a generator) or an (n, 2) array; ``limits`` a number (the max
    curvature); ``sampling`` a count."""
    if request is not None and type(request) is not dict and not isinstance(request, Mapping):
        raise TypeError(f"a /plan request is a mapping of its fields (a dict), not {type(request).__name__}")
    body = dict(request) if request else {}
    if fields:
        body.update((k, v) for k, v in fields.items() if v is not None)
    geo = body.get("frame") == "wgs84"
    for name in ("start", "goal"):
        value = body.get(name)
        if value is not None and type(value) is not dict:
            body[name] = _pose(value, geo)
    waypoints = body.get("waypoints")
    if waypoints is not None and (
        (isinstance(waypoints, np.ndarray) and waypoints.ndim == 2)
        or (isinstance(waypoints, Iterable) and not isinstance(waypoints, (str, bytes, Mapping, np.ndarray)))
    ):  # a list, a tuple, a generator or any other iterable of via points
        body["waypoints"] = [_point(w, geo) for w in waypoints]
    limits: Any = body.get("limits")
    if _is_number(limits):
        body["limits"] = {"max_curvature": float(limits)}
    sampling: Any = body.get("sampling")
    if _is_count(sampling):
        body["sampling"] = {"count": int(sampling)}
    return body


def profile_body(request: Mapping[str, Any] | None = None, **fields: Any) -> dict[str, Any]:
    """A /profile body from a dict and/or keyword arguments (``limits`` may be a number)."""
    body = {**(request or {}), **{k: v for k, v in fields.items() if v is not None}}
    if _is_number(body.get("limits")):
        body["limits"] = {"max_curvature": float(body["limits"])}
    if _is_count(body.get("sampling")):
        body["sampling"] = {"count": int(body["sampling"])}
    return body


# ------------------------------------------------------------------------ answers, errors --
def _retry_after(response: Reply) -> float | None:
    value = response.headers.get("retry-after")
    if value is None:
        return None
    try:
        return max(0.0, float(value))
    except ValueError:
        try:
            when = email.utils.parsedate_to_datetime(value)
        except (TypeError, ValueError):
            return None
        return max(0.0, when.timestamp() - time.time())


def _error(response: Reply) -> SmoothpathError:
    request_id = response.headers.get("x-request-id")
    retry_after = _retry_after(response)
    try:
        data = _loads(response.content)
    except ValueError:
        data = None
    if isinstance(data, dict) and isinstance(data.get("code"), str):
        return SmoothpathError(
            data["code"],
            str(data.get("message", "")),
            data.get("field"),
            status=response.status_code,
            detail=data.get("detail"),
            request_id=request_id,
            retry_after=retry_after,
        )
    text = response.text[:200] if response.content else response.reason_phrase
    location = response.headers.get("location") if 300 <= response.status_code < 400 else None
    if location is not None:  # a proxy's redirect (http -> https, another path): not followed
        text = (
            f"a redirect to {location}; the client does not follow redirects (a plan's body would go to "
            "another URL unasked): give that URL's base as base_url"
        )
    return SmoothpathError(
        f"http_{response.status_code}",
        f"the service answered {response.status_code}: {text}",
        status=response.status_code,
        request_id=request_id,
        retry_after=retry_after,
    )


def _bad_response(response: Reply, message: str) -> SmoothpathError:
    return SmoothpathError(
        "bad_response", message, status=response.status_code, request_id=response.headers.get("x-request-id")
    )


def _decode(response: Reply) -> Any:
    if response.status_code >= 300:  # the service answers 200 or an error; a 3xx is a proxy's redirect
        raise _error(response)
    try:
        return _loads(response.content)
    except ValueError as exc:
        raise _bad_response(response, f"the answer is not JSON ({exc})") from None


def _content_type(response: Reply) -> str:
    headers = response.headers
    value = headers.joined(b"content-type") if isinstance(headers, Headers) else headers.get("content-type")
    return (value or "").partition(";")[0].strip().lower()


def _decode_plan(response: Reply) -> PlanResult:
    """A /plan answer's PlanResult: from :func:`_decode`'s dict, or from the head and the tail of a
    binary-columns answer (:func:`smoothpath.client.results.binary_answer`)."""
    tail = None
    if response.status_code < 300 and _content_type(response) == BINARY_MEDIA_TYPE:
        try:
            answer, tail = binary_answer(response.content, _loads)
        except ValueError as exc:
            raise _bad_response(response, f"the answer does not decode ({exc})") from None
    else:
        answer = _decode(response)
    try:
        return plan_result(answer, tail)
    except (KeyError, AttributeError) as exc:  # a JSON answer that is not a plan's (no such member; not an object)
        raise _bad_response(response, f"the answer is not a plan ({exc})") from None


def _item(result: dict[str, Any], offset: int) -> PlanResult | SmoothpathError:
    index = result["index"] + offset
    if "code" in result:
        return SmoothpathError(
            result["code"], result["message"], result.get("field"), detail=result.get("detail"), index=index
        )
    return plan_result({**result, "index": index})


class _Bar:
    """A text progress bar on stderr (``progress=True``)."""

    def __init__(self, width: int = 30) -> None:
        self.width = width

    def __call__(self, done: int, total: int) -> None:
        filled = int(self.width * done / total) if total else self.width
        sys.stderr.write(f"\rsmoothpath batch [{'#' * filled}{'.' * (self.width - filled)}] {done}/{total}")
        if done >= total:
            sys.stderr.write("\n")
        sys.stderr.flush()


def _progress(progress: ProgressFn | bool | None) -> ProgressFn | None:
    if progress is True:
        return _Bar()
    return progress or None


def _chunks(items: Sequence[Any], size: int) -> list[tuple[int, Sequence[Any]]]:
    return [(first, items[first : first + size]) for first in range(0, len(items), size)]


class _Policy:
    """Settings and retry decisions shared by both clients."""

    def __init__(
        self,
        base_url: str,
        api_key: str | None,
        timeout: float | None,
        retries: int,
        backoff: float,
        max_backoff: float,
        max_batch_items: int,
        columns: Columns = "binary",
        max_batch_bytes: int = MAX_BATCH_BYTES,
        compress_batches: bool = False,
    ) -> None:
        if retries < 0 or backoff < 0 or max_backoff < 0:
            raise ValueError("retries, backoff and max_backoff must be >= 0")
        if not 1 <= max_batch_items:
            raise ValueError("max_batch_items must be >= 1")
        if not 1 <= max_batch_bytes:
            raise ValueError("max_batch_bytes must be >= 1")
        if columns not in _PLAN_HEADERS:
            raise ValueError(f"columns must be one of {', '.join(map(repr, _PLAN_HEADERS))}, not {columns!r}")
        self.base_url = base_url.rstrip("/")
        self.headers = {"user-agent": "smoothpath-client"}
        if api_key:
            self.headers["x-api-key"] = api_key
        self.timeout = timeout
        self.retries = retries
        self.backoff = backoff
        self.max_backoff = max_backoff
        self.max_batch_items = max_batch_items
        self.max_batch_bytes = max_batch_bytes
        #: Whether /plan/batch bodies go gzip-compressed, and the headers of a /plan/batch.
        self.compress_batches = bool(compress_batches)
        self.batch_headers = _BATCH_GZIP if compress_batches else _BATCH
        #: The headers of a /plan: raw or base64 float64 columns asked for, or plain JSON.
        self.plan_headers = _PLAN_HEADERS[columns]
        limits = httpx.Timeout(timeout)
        self.extensions = {"timeout": limits.as_dict()}
        #: (connect, read, write) time-outs in seconds, for HTTPClientTransport.exchange.
        self.timeouts = (limits.connect, limits.read, limits.write)
        self._heads: dict[tuple, list] = {}
        self._wire: dict[tuple[str, int], tuple[str, int, bytes]] = {}

    def request(self, path: str, content: bytes, headers: Mapping[str, str]) -> httpx.Request:
        """The POST of ``content`` to ``path``, as httpx.Client would build it (its headers, time-out)."""
        key = (path, tuple(headers.items()))
        head = self._heads.get(key)
        if head is None:
            head = self._heads[key] = [httpx.URL(self.base_url + path), {**self.headers, **headers}]
        return httpx.Request("POST", head[0], headers=head[1], content=content, extensions=self.extensions)

    def wire(self, path: str, headers: Mapping[str, str]) -> tuple[str, int, bytes]:
        """(host, port, head) of the POST to ``path`` with ``headers`` (one of this module's header dicts)
        for HTTPClientTransport.exchange: the same
        request line and headers as :meth:`request`'s."""
        key = (path, id(headers))  # the module's header dicts, which live as long as the module
        wire = self._wire.get(key)
        if wire is None:
            url = httpx.URL(self.base_url + path)
            port = url.port or 80
            authority = url.netloc.decode("ascii")  # host[:port], an IPv6 address in brackets (RFC 9110 Host)
            head = request_head("POST", url.raw_path.decode("ascii"), authority, {**self.headers, **headers})
            wire = self._wire[key] = (url.host, port, head)
        return wire

    def delay(self, attempt: int, retry_after: float | None) -> float:
        if retry_after is not None:
            return retry_after
        return min(self.max_backoff, self.backoff * 2.0**attempt) * (0.5 + 0.5 * random.random())

    def retryable(self, response: Reply) -> SmoothpathError | None:
        if response.status_code != 503:
            return None
        error = _error(response)
        return error if error.code in RETRY_CODES else None

    def batch_requests(
        self, first: int, items: Sequence[Any], samples: bool, frame: str | None
    ) -> Iterator[tuple[int, int, bytes]]:
        """(index of the first item, item count, JSON body) of the /plan/batch requests of ``items``
        (at most max_batch_items, the first at index ``first``): one request, or, while its body is
        larger than max_batch_bytes, its halves, each written when it is sent.  A single item over
        the limit is sent as it is (the service's 413 then says so).  With compress_batches the body
        is gzip-compressed (the limit is on the JSON, as the service's is on the inflated body)."""
        content = _dumps(self.batch_body(items, samples, frame))
        if len(content) <= self.max_batch_bytes or len(items) == 1:
            yield first, len(items), gzip.compress(content, BATCH_GZIP_LEVEL) if self.compress_batches else content
            return
        half = len(items) // 2
        yield from self.batch_requests(first, items[:half], samples, frame)
        yield from self.batch_requests(first + half, items[half:], samples, frame)

    def batch_body(self, items: Sequence[Any], samples: bool, frame: str | None) -> dict[str, Any]:
        geo = frame == "wgs84"
        body: dict[str, Any] = {
            # an item that is not a mapping goes as it is: the service answers it with a per-item
            # error (its index, "body: Input should be a JSON object"), the other items as usual
            "items": [
                (_geo_item(i) if geo else plan_body(i, frame=None)) if isinstance(i, Mapping) else i for i in items
            ],
            "samples": samples,
        }
        if frame is not None:
            body["frame"] = frame
        return body


def _geo_item(item: Mapping[str, Any]) -> dict[str, Any]:
    body = plan_body({**item, "frame": "wgs84"})
    if "frame" not in item:
        body.pop("frame")
    return body


#: What a closed client raises (httpx's words for its own requests).
_CLOSED = "Cannot send a request, as the client has been closed."

_TRANSPORT_ERRORS = (httpx.ConnectError, httpx.RemoteProtocolError, httpx.ReadError, httpx.WriteError)


def _transport_of(http: Any, base_url: str) -> Any:
    """The transport ``http`` (an httpx client) sends requests to ``base_url`` with: its mounts and the
    environment's proxies taken into account, as its own requests would be."""
    pick = getattr(http, "_transport_for_url", None)
    return pick(httpx.URL(base_url)) if pick is not None else http._transport


def _network_error(exc: Exception) -> SmoothpathError:
    if isinstance(exc, httpx.TimeoutException):
        return SmoothpathError("timeout", f"no answer within the time-out ({type(exc).__name__})")
    return SmoothpathError("network_error", f"{type(exc).__name__}: {exc}")


# ---------------------------------------------------------------------------------- Client --
class Client:
    """A synchronous client of one smoothpath service (see the module docstring).

    >>> with Client("http://127.0.0.1:8000") as sp:           # doctest: +SKIP
    ...     plan = sp.plan(start=(0, 0, 0), goal=(10, 5, 1.0), limits=1.0, sampling=200)
    ...     plan.samples.x, plan.length
    """

    def __init__(
        self,
        base_url: str = DEFAULT_URL,
        *,
        api_key: str | None = None,
        timeout: float | None = 30.0,
        retries: int = 3,
        backoff: float = 0.25,
        max_backoff: float = 10.0,
        max_batch_items: int = MAX_BATCH_ITEMS,
        transport: httpx.BaseTransport | None = None,
        fast_transport: bool = True,
        columns: Columns = "binary",
        max_batch_bytes: int = MAX_BATCH_BYTES,
        compress_batches: bool = False,
    ) -> None:
        self._policy = _Policy(
            base_url,
            api_key,
            timeout,
            retries,
            backoff,
            max_backoff,
            max_batch_items,
            columns,
            max_batch_bytes,
            compress_batches,
        )
        if transport is None and fast_transport and usable_for(self._policy.base_url):
            transport = HTTPClientTransport()  # plain http, no proxy: see smoothpath.client.transport
        self._http = httpx.Client(
            base_url=self._policy.base_url, headers=self._policy.headers, timeout=timeout, transport=transport
        )
        # POSTs go to the client's transport directly: httpx.Client's per-request machinery (auth and
        # redirect flows, cookies, event hooks), none of which this API uses, costs about 0.4 ms of
        # CPU per request, a third of a /plan's server time (bench/client_overhead.py); and for a plain
        # http:// service without a proxy that transport is HTTPClientTransport, a socket with
        # httptools reading the answers (fast_transport=False: httpx's own, about 0.5 ms more).
        self._transport = _transport_of(self._http, self._policy.base_url)
        # ... and with HTTPClientTransport, as bytes: a prebuilt head, no httpx Request or Response.
        self._direct = self._transport if isinstance(self._transport, HTTPClientTransport) else None
        self._sleep = time.sleep

    # -- plumbing
    def _send(self, path: str, content: bytes, headers: Mapping[str, str]) -> Reply:
        if self._direct is not None:
            host, port, head = self._policy.wire(path, headers)
            return decode_content(self._direct.exchange(host, port, head, content, self._policy.timeouts))
        request = self._policy.request(path, content, headers)
        response = self._transport.handle_request(request)
        try:
            response.read()
        finally:
            response.close()
        return response

    def _post(self, path: str, body: Any, headers: Mapping[str, str] = _JSON) -> Reply:
        if self._http.is_closed:  # as httpx refuses its own requests (GETs): no new connection
            raise RuntimeError(_CLOSED)
        content = body if type(body) is bytes else _dumps(body)
        policy = self._policy
        for attempt in range(policy.retries + 1):
            try:
                response = self._send(path, content, headers)
            except httpx.TimeoutException as exc:
                raise _network_error(exc) from None
            except httpx.DecodingError as exc:
                raise SmoothpathError("bad_response", f"the answer does not decode ({exc})") from None
            except _TRANSPORT_ERRORS as exc:
                if attempt == policy.retries:
                    raise _network_error(exc) from None
                self._sleep(policy.delay(attempt, None))
                continue
            retry = policy.retryable(response)
            if retry is None or attempt == policy.retries:
                return response
            self._sleep(policy.delay(attempt, retry.retry_after))
        raise AssertionError("unreachable")  # pragma: no cover

    def _get(self, path: str) -> Any:
        try:
            response = self._http.get(path)
        except (httpx.TimeoutException, *_TRANSPORT_ERRORS) as exc:
            raise _network_error(exc) from None
        return _decode(response)

    # -- the API
    def plan(self, request: Mapping[str, Any] | None = None, /, **fields: Any) -> PlanResult:
        """POST /plan: the plan of ``request`` (a dict) and/or ``fields`` (see :func:`plan_body`)."""
        return _decode_plan(self._post("/plan", plan_body(request, **fields), self._policy.plan_headers))

    def plan_geojson(self, request: Mapping[str, Any] | None = None, /, **fields: Any) -> dict[str, Any]:
        """POST /plan answered as GeoJSON (``Accept: application/geo+json``): the FeatureCollection."""
        return _decode(self._post("/plan", plan_body(request, **fields), _GEOJSON))

    def profile(self, request: Mapping[str, Any] | None = None, /, **fields: Any) -> ProfileResult:
        """POST /profile."""
        return profile_result(_decode(self._post("/profile", profile_body(request, **fields))))

    def plan_batch(
        self,
        items: Iterable[Mapping[str, Any]],
        *,
        samples: bool = False,
        frame: str | None = None,
        progress: ProgressFn | bool | None = None,
    ) -> list[PlanResult | SmoothpathError]:
        """POST /plan/batch, in as many requests of at most ``max_batch_items`` items and
        ``max_batch_bytes`` bytes of body as needed: one result per item, in order; an item the
        service refused is a SmoothpathError (with its ``index``), not raised. A request that fails
        as a whole raises."""
        items = list(items)
        report = _progress(progress)
        policy = self._policy
        out: list[PlanResult | SmoothpathError] = []
        for first, chunk in _chunks(items, policy.max_batch_items):
            for start, _, content in policy.batch_requests(first, chunk, samples, frame):
                answer = _decode(self._post("/plan/batch", content, policy.batch_headers))
                out.extend(_item(r, start) for r in answer["results"])
                if report is not None:
                    report(len(out), len(items))
        return out

    def health(self) -> dict[str, Any]:
        return self._get("/health")

    def ready(self) -> dict[str, Any]:
        """GET /ready: the answer when ready, else SmoothpathError(code="not_ready")."""
        return self._get("/ready")

    def close(self) -> None:
        self._http.close()

    def __enter__(self) -> Client:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


# ----------------------------------------------------------------------------- AsyncClient --
class AsyncClient:
    """The asynchronous twin of :class:`Client` (same arguments, same results, ``await`` each call).
    ``plan_batch`` sends up to ``concurrency`` of its requests at a time (default 1)."""

    def __init__(
        self,
        base_url: str = DEFAULT_URL,
        *,
        api_key: str | None = None,
        timeout: float | None = 30.0,
        retries: int = 3,
        backoff: float = 0.25,
        max_backoff: float = 10.0,
        max_batch_items: int = MAX_BATCH_ITEMS,
        transport: httpx.AsyncBaseTransport | None = None,
        fast_transport: bool = True,
        columns: Columns = "binary",
        max_batch_bytes: int = MAX_BATCH_BYTES,
        compress_batches: bool = False,
    ) -> None:
        self._policy = _Policy(
            base_url,
            api_key,
            timeout,
            retries,
            backoff,
            max_backoff,
            max_batch_items,
            columns,
            max_batch_bytes,
            compress_batches,
        )
        if transport is None and fast_transport and usable_for(self._policy.base_url):
            transport = AsyncHTTPClientTransport()  # as Client does, on asyncio streams
        self._http = httpx.AsyncClient(
            base_url=self._policy.base_url, headers=self._policy.headers, timeout=timeout, transport=transport
        )
        self._transport = _transport_of(self._http, self._policy.base_url)  # as Client does
        self._direct = self._transport if isinstance(self._transport, AsyncHTTPClientTransport) else None
        self._sleep = asyncio.sleep

    async def _send(self, path: str, content: bytes, headers: Mapping[str, str]) -> Reply:
        if self._direct is not None:
            host, port, head = self._policy.wire(path, headers)
            return decode_content(await self._direct.exchange(host, port, head, content, self._policy.timeouts))
        request = self._policy.request(path, content, headers)
        response = await self._transport.handle_async_request(request)
        try:
            await response.aread()
        finally:
            await response.aclose()
        return response

    async def _post(self, path: str, body: Any, headers: Mapping[str, str] = _JSON) -> Reply:
        if self._http.is_closed:  # as httpx refuses its own requests (GETs): no new connection
            raise RuntimeError(_CLOSED)
        content = body if type(body) is bytes else _dumps(body)
        policy = self._policy
        for attempt in range(policy.retries + 1):
            try:
                response = await self._send(path, content, headers)
            except httpx.TimeoutException as exc:
                raise _network_error(exc) from None
            except httpx.DecodingError as exc:
                raise SmoothpathError("bad_response", f"the answer does not decode ({exc})") from None
            except _TRANSPORT_ERRORS as exc:
                if attempt == policy.retries:
                    raise _network_error(exc) from None
                await self._sleep(policy.delay(attempt, None))
                continue
            retry = policy.retryable(response)
            if retry is None or attempt == policy.retries:
                return response
            await self._sleep(policy.delay(attempt, retry.retry_after))
        raise AssertionError("unreachable")  # pragma: no cover

    async def _get(self, path: str) -> Any:
        try:
            response = await self._http.get(path)
        except (httpx.TimeoutException, *_TRANSPORT_ERRORS) as exc:
            raise _network_error(exc) from None
        return _decode(response)

    async def plan(self, request: Mapping[str, Any] | None = None, /, **fields: Any) -> PlanResult:
        answer = await self._post("/plan", plan_body(request, **fields), self._policy.plan_headers)
        return _decode_plan(answer)

    async def plan_geojson(self, request: Mapping[str, Any] | None = None, /, **fields: Any) -> dict[str, Any]:
        return _decode(await self._post("/plan", plan_body(request, **fields), _GEOJSON))

    async def profile(self, request: Mapping[str, Any] | None = None, /, **fields: Any) -> ProfileResult:
        return profile_result(_decode(await self._post("/profile", profile_body(request, **fields))))

    async def plan_batch(
        self,
        items: Iterable[Mapping[str, Any]],
        *,
        samples: bool = False,
        frame: str | None = None,
        progress: ProgressFn | bool | None = None,
        concurrency: int = 1,
    ) -> list[PlanResult | SmoothpathError]:
        items = list(items)
        if concurrency < 1:
            raise ValueError("concurrency must be >= 1")
        report = _progress(progress)
        chunks = _chunks(items, self._policy.max_batch_items)
        parts: dict[int, list[PlanResult | SmoothpathError]] = {}
        gate = asyncio.Semaphore(concurrency)
        done = 0

        async def one(first: int, chunk: Sequence[Any]) -> None:
            nonlocal done
            requests = self._policy.batch_requests(first, chunk, samples, frame)
            while True:
                async with gate:  # (each body written once its request may go: at most concurrency held)
                    request = next(requests, None)
                    if request is None:
                        return
                    start, count, content = request
                    answer = _decode(await self._post("/plan/batch", content, self._policy.batch_headers))
                parts[start] = [_item(r, start) for r in answer["results"]]
                done += count
                if report is not None:
                    report(done, len(items))

        await asyncio.gather(*(one(first, chunk) for first, chunk in chunks))
        return [result for start in sorted(parts) for result in parts[start]]

    async def health(self) -> dict[str, Any]:
        return await self._get("/health")

    async def ready(self) -> dict[str, Any]:
        return await self._get("/ready")

    async def aclose(self) -> None:
        await self._http.aclose()

    async def __aenter__(self) -> AsyncClient:
        return self

    async def __aexit__(self, *exc: Any) -> None:
        await self.aclose()
