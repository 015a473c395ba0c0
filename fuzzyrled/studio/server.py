"""The studio's web server: the page, the JSON API, and the guard in front of both.

Security (the server edits files on the user's disk, so a web page elsewhere must not reach it):

- it listens on 127.0.0.1 unless told otherwise (``fuzzyrled studio --host``, with a warning);
- every request carries the session's random token (the ``token`` query parameter of the URL the
  command prints, then a cookie, or the ``X-Studio-Token`` header the page sends): a request
  without one is refused with 401, one with a wrong token with 403;
- a request body is at most :data:`MAX_BODY` bytes (413 beyond);
- files: the opened file, and files the page names inside its folder (checked after resolving,
  :meth:`fuzzyrled.studio.session.Session.inside`; 403 otherwise);
- nothing the page sends is evaluated: it is plain data validated as a ruleset (whose formula
  terms go through the formula sandbox of :mod:`fuzzyrled.formula`).

The API (JSON bodies; every endpoint is listed in :func:`create_app`):

=======================  =================================================================
``GET /api/session``     the file, its format and its data
``POST /api/validate``   ``{data}`` -> the issues ``fuzzyrled validate`` would print
``POST /api/evaluate``   ``{data, view}`` -> issues, term curves, surface, rule viewer
``POST /api/diff``       ``{data}`` -> the unified diff saving would make
``POST /api/save``       ``{data}`` -> writes the file (refused when invalid or changed on disk)
``POST /api/replay``     ``{data, scenario, duration?}`` -> metrics, pictures, time series
``POST /api/sweep``      ``{data, scenario, samples?}`` -> success rate of a quick sweep
=======================  =================================================================
"""

from __future__ import annotations

import hmac
import json
import time
from collections import OrderedDict
from collections.abc import Awaitable, Callable, MutableMapping
from http.cookies import SimpleCookie
from pathlib import Path
from typing import Any
from urllib.parse import parse_qs

from starlette.applications import Starlette
from starlette.concurrency import run_in_threadpool
from starlette.requests import Request
from starlette.responses import HTMLResponse, JSONResponse, Response
from starlette.routing import Mount, Route
from starlette.staticfiles import StaticFiles

from fuzzyrled.engine import Controller
from fuzzyrled.errors import FuzzyError
from fuzzyrled.studio.session import Candidate, PathRefused, Session, from_json, to_json

__all__ = ["MAX_BODY", "TOKEN_COOKIE", "create_app"]

MAX_BODY = 1_000_000
"""Largest request body accepted [bytes]."""

TOKEN_COOKIE = "fuzzyrled_studio_token"

MAX_DURATION = 600.0
"""Longest replay the page may ask for [s of simulated time]."""

RECENT = 8
"""States of the ruleset whose compiled controller the server keeps."""
STATIC = Path(__file__).with_name("static")

Scope = MutableMapping[str, Any]
Message = MutableMapping[str, Any]
Receive = Callable[[], Awaitable[Message]]
Send = Callable[[Message], Awaitable[None]]
ASGIApp = Callable[[Scope, Receive, Send], Awaitable[None]]


class BadRequest(FuzzyError):
    """A request the page should never send: malformed JSON, missing fields."""


def reply(content: Any, status: int = 200) -> JSONResponse:
    """A JSON response; infinities and NaN travel as ``".inf"`` / ``"-.inf"`` / ``".nan"``."""
    return JSONResponse(to_json(content), status_code=status)


class Guard:
    """ASGI middleware: the token on every request, and a bounded request body.

    Parameters
    ----------
    app : ASGI application
    token : str
        The session's secret.
    max_body : int
        Largest body accepted [bytes].
    """

    def __init__(self, app: ASGIApp, token: str, max_body: int = MAX_BODY) -> None:
        self.app, self.token, self.max_body = app, token, max_body

    def presented(self, scope: Scope) -> str | None:
        """The token a request carries (query, header or cookie), or None."""
        query = parse_qs(scope.get("query_string", b"").decode("latin-1"))
        if "token" in query:
            return query["token"][0]
        headers = {k.decode("latin-1").lower(): v.decode("latin-1") for k, v in scope["headers"]}
        if "x-studio-token" in headers:
            return headers["x-studio-token"]
        cookie = SimpleCookie(headers.get("cookie", ""))
        return cookie[TOKEN_COOKIE].value if TOKEN_COOKIE in cookie else None

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        token = self.presented(scope)
        if token is None:
            await _refuse(send, 401, "no token: open the URL `fuzzyrled studio` printed")
            return
        if not hmac.compare_digest(token.encode("utf-8", "replace"), self.token.encode()):
            await _refuse(send, 403, "wrong token: open the URL `fuzzyrled studio` printed")
            return
        body = bytearray()
        more = True
        while more:
            message = await receive()
            if message["type"] == "http.disconnect":
                return
            body += message.get("body", b"")
            more = message.get("more_body", False)
            if len(body) > self.max_body:
                await _refuse(send, 413, f"request body over {self.max_body:,} bytes")
                return
        delivered = False

        async def replay() -> Message:
            nonlocal delivered
            if delivered:
                return await receive()
            delivered = True
            return {"type": "http.request", "body": bytes(body), "more_body": False}

        await self.app(scope, replay, send)


async def _refuse(send: Send, status: int, message: str) -> None:
    data = json.dumps({"error": message}).encode()
    headers = [(b"content-type", b"application/json"), (b"content-length", str(len(data)).encode())]
    await send({"type": "http.response.start", "status": status, "headers": headers})
    await send({"type": "http.response.body", "body": data})


async def _body(request: Request) -> dict[str, Any]:
    try:
        body = json.loads(await request.body())
    except (ValueError, UnicodeDecodeError, RecursionError) as exc:
        raise BadRequest(f"expected a JSON body ({type(exc).__name__})") from exc
    if not isinstance(body, dict):
        raise BadRequest("expected a JSON object")
    return body


def _data(body: dict[str, Any]) -> Any:
    if "data" not in body:
        raise BadRequest("expected the ruleset as 'data'")
    _check_depth(body["data"])
    return from_json(body["data"])


def _check_depth(value: Any) -> None:
    """Refuse data nested deeper than a ruleset ever is (the YAML reader's limit)."""
    from fuzzyrled.io.located import DEFAULT_LIMITS

    stack = [(value, 1)]
    while stack:
        node, depth = stack.pop()
        if depth > DEFAULT_LIMITS.max_depth:
            raise BadRequest(f"data nested deeper than {DEFAULT_LIMITS.max_depth} levels")
        children = (
            node.values() if isinstance(node, dict) else node if isinstance(node, list) else ()
        )
        stack.extend((child, depth + 1) for child in children)


def _issues(candidate: Candidate) -> list[dict[str, Any]]:
    return [
        {
            "text": str(issue),
            "message": issue.message,
            "path": list(issue.path),
            "line": issue.line,
            "column": issue.column,
        }
        for issue in candidate.issues
    ]


class Api:
    """The endpoints, over one :class:`~fuzzyrled.studio.session.Session`."""

    def __init__(self, session: Session, token: str) -> None:
        self.session, self.token = session, token
        # the last few states evaluated: picking a point, or dragging back, recompiles nothing
        self._recent: OrderedDict[str, tuple[Candidate, Controller | None]] = OrderedDict()

    def _compiled(self, data: Any) -> tuple[Candidate, Controller | None]:
        """``data`` checked and compiled (remembered for the last :data:`RECENT` states)."""
        import fuzzyrled

        key = json.dumps(data, default=str)
        if key in self._recent:
            self._recent.move_to_end(key)
            return self._recent[key]
        candidate = self.session.check(data)
        ctl = None if candidate.ruleset is None else fuzzyrled.compile(candidate.ruleset)
        self._recent[key] = (candidate, ctl)
        while len(self._recent) > RECENT:
            self._recent.popitem(last=False)
        return candidate, ctl

    async def index(self, request: Request) -> Response:
        html = (STATIC / "index.html").read_text(encoding="utf-8")
        html = html.replace("{{TOKEN}}", self.token)
        response = HTMLResponse(html, headers={"Cache-Control": "no-store"})
        response.set_cookie(TOKEN_COOKIE, self.token, httponly=True, samesite="strict")
        return response

    async def state(self, request: Request) -> Response:
        from fuzzyrled.studio.replay import scenario_names

        s = self.session
        return reply(
            {
                "display": s.display,
                "format": s.fmt,
                "target": str(s.target),
                "folder": str(s.folder),
                "exists": s.target.exists(),
                "data": s.data,
                "scenarios": scenario_names(),
            }
        )

    async def validate(self, request: Request) -> Response:
        data = _data(await _body(request))
        candidate = await run_in_threadpool(self.session.candidate, data)
        return reply({"valid": candidate.ruleset is not None, "issues": _issues(candidate)})

    async def evaluate(self, request: Request) -> Response:
        body = await _body(request)
        data, view = _data(body), body.get("view") or {}
        # on the event loop itself: a drag's evaluation takes milliseconds, and handing it to a
        # worker thread and back costs two wake-ups, tens of ms on a busy machine (measured by
        # benchmarks/bench_studio.py); replays and sweeps, which take seconds, go to threads
        return reply(self._evaluate(data, view))

    def _evaluate(self, data: Any, view: dict[str, Any]) -> dict[str, Any]:
        from fuzzyrled.studio.compute import rule_viewer, surface, term_curves

        start = time.perf_counter()
        candidate, ctl = self._compiled(data)
        result: dict[str, Any] = {
            "valid": candidate.ruleset is not None,
            "issues": _issues(candidate),
        }
        rs = candidate.ruleset
        if rs is None or ctl is None:
            return result
        inputs, outputs = list(rs.inputs), list(rs.outputs)
        x = _choice(view.get("x"), inputs, 0)
        y = _choice(view.get("y"), inputs, min(1, len(inputs) - 1))
        output = _choice(view.get("output"), outputs, 0)
        point = _point(view.get("point"), rs)
        result["curves"] = term_curves(rs)
        result["surface"] = surface(ctl, x, y, output, int(view.get("n", 201)), point)
        result["surface"].update(x_name=x, y_name=y, output=output)
        result["viewer"] = rule_viewer(ctl, point)
        result["server_ms"] = 1e3 * (time.perf_counter() - start)
        return result

    async def diff(self, request: Request) -> Response:
        data = _data(await _body(request))
        candidate = await run_in_threadpool(self.session.candidate, data)
        return reply(
            {
                "valid": candidate.ruleset is not None,
                "issues": _issues(candidate),
                "preserved": candidate.preserved,
                "diff": self.session.diff(candidate.text),
            }
        )

    async def save(self, request: Request) -> Response:
        data = _data(await _body(request))
        return await run_in_threadpool(self._save, data)

    def _save(self, data: Any) -> Response:
        session = self.session
        with session.lock:
            candidate = session.candidate(data)
            if candidate.ruleset is None:
                body = {"error": "not saved: the ruleset is invalid", "issues": _issues(candidate)}
                return reply(body, 422)
            if session.changed_on_disk():
                message = f"not saved: {session.target} changed on disk since it was opened"
                return reply({"error": message}, 409)
            diff = session.diff(candidate.text)
            session.save(candidate.text)
            self._recent.clear()  # messages name lines of the saved text
            return reply({"saved": str(session.target), "diff": diff, "data": session.data})

    async def replay(self, request: Request) -> Response:
        body = await _body(request)
        return await run_in_threadpool(self._run, body, False)

    async def sweep(self, request: Request) -> Response:
        body = await _body(request)
        return await run_in_threadpool(self._run, body, True)

    def _run(self, body: dict[str, Any], sweep: bool) -> Response:
        from fuzzyrled.studio import replay

        candidate = self.session.candidate(_data(body))
        if candidate.ruleset is None:
            return reply({"error": "the ruleset is invalid", "issues": _issues(candidate)}, 422)
        scenario = self._scenario(str(body.get("scenario") or "paper_case1"))
        duration = None if body.get("duration") is None else float(body["duration"])
        if duration is not None and not 0 < duration <= MAX_DURATION:
            raise BadRequest(f"duration: expected seconds in (0, {MAX_DURATION:g}], got {duration}")
        if sweep:
            samples = int(body.get("samples", replay.SWEEP_SAMPLES))
            if not 1 <= samples <= replay.MAX_SWEEP_SAMPLES:
                most = replay.MAX_SWEEP_SAMPLES
                raise BadRequest(f"samples: expected 1 .. {most}, got {samples}")
            return reply(replay.quick_sweep(candidate.ruleset, scenario, samples, duration))
        animation = bool(body.get("animation", True))
        return reply(replay.run(candidate.ruleset, scenario, duration, animation=animation))

    def _scenario(self, name: str) -> str | Path:
        from fuzzyrled.studio.replay import scenario_names

        if name in scenario_names():
            return name
        return self.session.inside(name)


def _choice(value: Any, names: list[str], default: int) -> str:
    """``value`` when it is one of ``names``, else ``names[default]``."""
    return value if isinstance(value, str) and value in names else names[default]


def _point(value: Any, rs: Any) -> dict[str, float]:
    point: dict[str, float] = {}
    for name, var in rs.inputs.items():
        raw = value.get(name) if isinstance(value, dict) else None
        lo, hi = var.range
        number = float(raw) if isinstance(raw, (int, float)) else 0.5 * (lo + hi)
        point[name] = min(max(number, lo), hi)
    return point


Handler = Callable[[Request], Awaitable[Response]]


def _errors(handler: Handler) -> Handler:
    """Turn the package's own errors into JSON answers: 400, 403, 422."""

    async def guarded(request: Request) -> Response:
        try:
            return await handler(request)
        except BadRequest as exc:
            return reply({"error": str(exc)}, 400)
        except PathRefused as exc:
            return reply({"error": str(exc)}, 403)
        except FuzzyError as exc:
            return reply({"error": str(exc)}, 422)
        except (TypeError, ValueError) as exc:  # a field of the wrong type
            return reply({"error": f"bad request: {exc}"}, 400)

    return guarded


def create_app(session: Session, token: str, *, max_body: int = MAX_BODY) -> Guard:
    """The studio's ASGI application over ``session``, guarded by ``token``.

    Examples
    --------
    >>> from starlette.testclient import TestClient
    >>> from fuzzyrled.studio.session import open_session
    >>> import pathlib, tempfile
    >>> app = create_app(open_session("new", pathlib.Path(tempfile.mkdtemp())), "t0k")
    >>> client = TestClient(app)
    >>> client.get("/api/session").status_code, client.get("/api/session?token=t0k").status_code
    (401, 200)
    """
    api = Api(session, token)
    routes = [
        Route("/", api.index),
        Route("/api/session", _errors(api.state)),
        Route("/api/validate", _errors(api.validate), methods=["POST"]),
        Route("/api/evaluate", _errors(api.evaluate), methods=["POST"]),
        Route("/api/diff", _errors(api.diff), methods=["POST"]),
        Route("/api/save", _errors(api.save), methods=["POST"]),
        Route("/api/replay", _errors(api.replay), methods=["POST"]),
        Route("/api/sweep", _errors(api.sweep), methods=["POST"]),
        Mount("/static", StaticFiles(directory=STATIC), name="static"),
    ]
    return Guard(Starlette(routes=routes), token, max_body)
