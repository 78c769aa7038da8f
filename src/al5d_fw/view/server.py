"""The view page's web server: a Starlette app on uvicorn, in a thread of its own.

Routes: ``/`` the page, ``/static/<name>`` its script and style sheet (package data in
``static/``, read once; nothing is fetched from elsewhere), ``/api/info`` what the page
shows (``kind``: ``live`` or ``trace``), and the source's own:

- live (:class:`LiveSource`): ``/events``, a server-sent event stream with one message per
  published state (``{"frame": ..., "packets": [...]}``, :func:`~al5d_fw.view.model.render`)
  and an ``end`` event when serve stops; ``/api/state``, the newest message once;
- trace (:class:`TraceSource`): ``/api/frames?from=C&to=C``, the frames of a window of
  virtual time (cycles) and their packets.

:class:`ViewServer` binds the socket in :meth:`~ViewServer.open` (so a busy port fails at
once), runs uvicorn on its own event loop in :meth:`~ViewServer.start` (no signal handlers:
it is not the main thread) and :meth:`~ViewServer.close` ends the streams, stops uvicorn
(``should_exit``), frees the port and joins the thread. The web thread never touches the
board: it reads what the board thread handed over (:class:`~al5d_fw.view.hub.Hub`) or the
frames computed before it started.
"""

from __future__ import annotations

import asyncio
import json
import socket
import threading
import time
from collections.abc import AsyncIterator, Callable
from importlib import resources
from typing import Protocol

import uvicorn
from starlette.applications import Starlette
from starlette.requests import Request
from starlette.responses import JSONResponse, Response, StreamingResponse
from starlette.routing import BaseRoute, Route

from al5d_fw.errors import Al5dError
from al5d_fw.link.tcp import exposure_warning, format_address, listen
from al5d_fw.view.frames import MAX_WINDOW_CYCLES, TraceFrames
from al5d_fw.view.hub import Hub
from al5d_fw.view.model import JsonObject, ViewState, packet_json, render

ASSETS = {
    "index.html": "text/html; charset=utf-8",
    "view.js": "text/javascript; charset=utf-8",
    "view.css": "text/css; charset=utf-8",
}
"""The page's files in ``static/`` and their media types."""
START_TIMEOUT_S = 10.0
JOIN_S = 5.0
GRACEFUL_S = 2
"""Seconds uvicorn waits for responses still running at a stop before it cancels them."""


class ViewServerError(Al5dError, OSError):
    """The web server did not start."""


def read_assets() -> dict[str, bytes]:
    """The page's files (name -> bytes) from the package."""
    static = resources.files("al5d_fw.view") / "static"
    return {name: (static / name).read_bytes() for name in ASSETS}


def _json(data: object) -> bytes:
    return json.dumps(data, separators=(",", ":")).encode()


class Source(Protocol):
    """What a page shows: its ``/api/info``, its own routes, and an end (:meth:`close`)."""

    def info(self) -> JsonObject:
        """The page's ``/api/info``."""

    def routes(self) -> list[BaseRoute]:
        """The source's routes."""

    def close(self) -> None:
        """End what is still being sent (any thread)."""


class LiveSource:
    """The live board's states from ``hub`` as a server-sent event stream."""

    def __init__(self, hub: Hub) -> None:
        self.hub = hub
        self.streams = 0
        """Event streams opened so far."""
        self._encoded: tuple[int, bytes] = (0, b"")

    def info(self) -> JsonObject:
        """``kind: live``."""
        return {"kind": "live"}

    def routes(self) -> list[BaseRoute]:
        """``/events`` and ``/api/state``."""
        return [Route("/events", self._events), Route("/api/state", self._state)]

    def close(self) -> None:
        """Every open stream sends ``end`` and finishes."""
        self.hub.close()

    def _message(self, seq: int, state: ViewState) -> bytes:
        """The JSON of a published state, encoded once for every stream (on the loop)."""
        if self._encoded[0] != seq:
            packets = [packet_json(row) for row in state.packets]
            self._encoded = (seq, _json({"frame": render(state), "packets": packets}))
        return self._encoded[1]

    async def _events(self, request: Request) -> Response:
        self.streams += 1

        async def stream() -> AsyncIterator[bytes]:
            seq = 0
            while (published := await self.hub.next(seq)) is not None:
                seq, state = published
                yield b"data: " + self._message(seq, state) + b"\n\n"
            yield b"event: end\ndata: {}\n\n"

        headers = {"Cache-Control": "no-cache", "X-Accel-Buffering": "no"}
        return StreamingResponse(stream(), media_type="text/event-stream", headers=headers)

    async def _state(self, request: Request) -> Response:
        published = self.hub.latest()
        if published is None:
            return JSONResponse({"error": "no state yet"}, status_code=503)
        return Response(self._message(*published), media_type="application/json")


class TraceSource:
    """A trace's frames, by window of virtual time."""

    def __init__(self, frames: TraceFrames) -> None:
        self.frames = frames

    def info(self) -> JsonObject:
        """``kind: trace`` and the trace's header, extent and frame period (cycles)."""
        frames = self.frames
        header = frames.header
        return {
            "kind": "trace",
            "trace": str(frames.path),
            "scenario": header.scenario,
            "firmware": header.firmware,
            "fixmath": header.fixmath,
            "verbose": header.verbose,
            "start": frames.start,
            "end": frames.end,
            "frame_cycles": frames.frame_cycles,
        }

    def routes(self) -> list[BaseRoute]:
        """``/api/frames``."""
        return [Route("/api/frames", self._frames)]

    def close(self) -> None:
        """Nothing runs long."""

    async def _frames(self, request: Request) -> Response:
        try:
            start = int(request.query_params.get("from", "0"))
            stop = int(request.query_params.get("to", str(start + MAX_WINDOW_CYCLES)))
        except ValueError:
            return JSONResponse({"error": "from and to are cycles (integers)"}, status_code=400)
        states, packets = self.frames.window(start, stop)
        body = {
            "from": start,
            "to": min(stop, start + MAX_WINDOW_CYCLES),
            "frames": [render(state) for state in states],
            "packets": [packet_json(row) for row in packets],
        }
        return Response(_json(body), media_type="application/json")


def make_app(source: Source) -> Starlette:
    """The ASGI app of the page for ``source``."""
    assets = read_assets()

    def asset(name: str) -> Response:
        return Response(assets[name], media_type=ASSETS[name])

    async def page(request: Request) -> Response:
        return asset("index.html")

    async def static(request: Request) -> Response:
        name = request.path_params["name"]
        if name not in assets or name == "index.html":
            return Response("not found", status_code=404, media_type="text/plain")
        return asset(name)

    async def info(request: Request) -> Response:
        return JSONResponse(source.info())

    routes: list[BaseRoute] = [
        Route("/", page),
        Route("/static/{name}", static),
        Route("/api/info", info),
        *source.routes(),
    ]
    return Starlette(routes=routes)


class ViewServer:
    """The page for ``source`` served on ``address`` (host, port; port 0: any free one);
    ``on_loop`` is called on the web thread's loop before it serves (the hub binds there);
    ``watchers`` names what a viewer sees, for the exposure warning."""

    def __init__(
        self,
        source: Source,
        address: tuple[str, int],
        watchers: str,
        on_loop: Callable[[asyncio.AbstractEventLoop], None] | None = None,
    ) -> None:
        self.source = source
        self.requested = address
        self.address: tuple[str, int] | None = None
        self.watchers = watchers
        self._on_loop = on_loop
        self._socket: socket.socket | None = None
        self._server: uvicorn.Server | None = None
        self._thread: threading.Thread | None = None
        self._failure: BaseException | None = None

    @property
    def url(self) -> str:
        """``http://127.0.0.1:8123/``."""
        assert self.address is not None
        return f"http://{format_address(self.address)}/"

    def open(self) -> None:
        """Bind and listen (OSError when the address is taken or not local)."""
        self._socket, self.address = listen(self.requested)

    def exposure(self) -> str | None:
        """A warning when the bound address is not a loopback one (None when it is)."""
        assert self.address is not None
        return exposure_warning(
            f"view {self.url}",
            self.address[0],
            f"open the page and watch {self.watchers}",
            "the page",
        )

    def start(self) -> None:
        """Serve in a thread of its own; ViewServerError if uvicorn does not come up."""
        assert self._socket is not None, "open() first"
        config = uvicorn.Config(
            make_app(self.source),
            log_config=None,
            log_level="warning",
            access_log=False,
            lifespan="off",
            http="h11",
            ws="none",
            timeout_graceful_shutdown=GRACEFUL_S,
        )
        self._server = uvicorn.Server(config)
        self._thread = threading.Thread(target=self._run, name="view web", daemon=True)
        self._thread.start()
        deadline = time.monotonic() + START_TIMEOUT_S
        while not self._server.started:
            if not self._thread.is_alive() or time.monotonic() > deadline:
                self.close()
                reason = repr(self._failure) if self._failure else "it did not start in time"
                raise ViewServerError(f"view {self.url}: the web server failed: {reason}")
            time.sleep(0.005)

    def _run(self) -> None:
        try:
            asyncio.run(self._serve())
        except BaseException as error:  # reported by start() or ignored at close
            self._failure = error

    async def _serve(self) -> None:
        assert self._server is not None and self._socket is not None
        if self._on_loop is not None:
            self._on_loop(asyncio.get_running_loop())
        await self._server.serve(sockets=[self._socket])

    def close(self) -> None:
        """End the streams, stop the server, free the port, join the thread."""
        self.source.close()
        if self._server is not None:
            self._server.should_exit = True
        if self._thread is not None:
            self._thread.join(JOIN_S)
            if self._thread.is_alive() and self._server is not None:
                self._server.force_exit = True
                self._thread.join(JOIN_S)
        if self._socket is not None:
            self._socket.close()
