"""The study web server (FastAPI + uvicorn): the participant API, the WebSocket game, the
admin page and the data download. See the README's ``Browser study`` section.

``create_app(config, data_dir)`` builds the ASGI app; ``run_in_thread(config, data_dir)``
serves it from a background thread (tests, benchmarks). Data lives in ``data_dir``:
``episodes/`` (one episode file per participant-round) and ``study.sqlite``.
"""

from __future__ import annotations

import asyncio
import functools
import gc
import hmac
import html
import json
import os
import secrets
import shutil
import tempfile
import threading
import time
import zipfile
from collections import deque
from concurrent.futures import ThreadPoolExecutor
from contextlib import asynccontextmanager
from pathlib import Path
from typing import Any

import numpy as np
from fastapi import FastAPI, Request, WebSocket, WebSocketDisconnect
from fastapi.responses import FileResponse, HTMLResponse, JSONResponse, Response
from fastapi.staticfiles import StaticFiles
from starlette.background import BackgroundTask

from .config import StudyConfig, paper_config
from .db import StudyDB
from .game import stage_layout, warm_up
from .protocol import ProtocolError, check_participant
from .recorder import recover
from .session import ParticipantSession

STATIC_DIR = Path(__file__).resolve().parent / "static"
#: Largest HTTP request body accepted (bytes).
MAX_BODY_BYTES = 4096
#: Largest WebSocket message the server reads at all (bytes); larger ones close the socket.
WS_MAX_SIZE = 65536
#: Tick lateness samples kept for the statistics: the latest ticks (seconds each).
LATENESS_SAMPLES = 100_000

_HEADERS = {
    "X-Content-Type-Options": "nosniff",
    "Referrer-Policy": "no-referrer",
    "X-Frame-Options": "DENY",
    "Cache-Control": "no-store",
}


class StudyServer:
    """The server's state: configuration, data folder, database, live sessions."""

    def __init__(self, config: StudyConfig, data_dir: str | os.PathLike,
                 admin_token: str | None = None) -> None:
        self.config = config
        self.data = Path(data_dir)
        self.episodes = self.data / "episodes"
        self.episodes.mkdir(parents=True, exist_ok=True)
        self.db = StudyDB(self.data / "study.sqlite")
        self.admin_token = admin_token or secrets.token_urlsafe(24)
        self.sessions: dict[str, ParticipantSession] = {}
        #: One thread compresses and moves finished rounds into place, off the game loops.
        self.saver = ThreadPoolExecutor(max_workers=1, thread_name_prefix="study-saver")
        self.lateness: deque[float] = deque(maxlen=LATENESS_SAMPLES)
        self.started = time.time()
        tmp = self.data / "config.json.tmp"
        tmp.write_text(json.dumps(config.to_json(), indent=1) + "\n")
        os.replace(tmp, self.data / "config.json")
        self._recover()
        warm_up(config)

    def _recover(self) -> None:
        """Rounds left running by a crash are closed as incomplete (their files stay, cut off
        at the last flush) and their participants move on to the next stage."""
        recover(self.episodes)
        for r in self.db.running_rounds():
            self.db.end_round(r["participant"], r["stage_index"], "incomplete", "interrupted",
                              r["score"] or 0, r["ticks"] or 0, r["file"])
            nxt = r["stage_index"] + 1
            self.db.set_stage(r["participant"], nxt, nxt >= len(self.config.stages))
            self.db.log(r["participant"], "recovered", {"stage_index": r["stage_index"]})

    def session(self, pid: str) -> ParticipantSession:
        s = self.sessions.get(pid)
        if s is None:
            s = self.sessions[pid] = ParticipantSession(self, pid)
        return s

    def is_admin(self, token: str | None) -> bool:
        """Constant-time comparison with the admin token."""
        if not token:
            return False
        return hmac.compare_digest(token.encode("utf-8", "replace"),
                                   self.admin_token.encode("utf-8"))

    def stats(self) -> dict[str, Any]:
        """Tick lateness (ms) over the latest ``LATENESS_SAMPLES`` ticks, and the live
        sessions."""
        late = np.fromiter(self.lateness, dtype=float) * 1000
        out: dict[str, Any] = {"ticks": int(late.size),
                               "live_rounds": sum(s.round is not None
                                                  for s in self.sessions.values()),
                               "connected": sum(s.conn is not None
                                                for s in self.sessions.values())}
        if late.size:
            out.update({"lateness_ms_p50": float(np.percentile(late, 50)),
                        "lateness_ms_p99": float(np.percentile(late, 99)),
                        "lateness_ms_max": float(late.max())})
        return out

    def close(self) -> None:
        self.saver.shutdown(wait=True)
        for s in self.sessions.values():
            s.close_now()
        self.db.close()


def _error(status: int, message: str) -> JSONResponse:
    return JSONResponse({"error": message}, status_code=status)


def _bearer(request: Request) -> str | None:
    value = request.headers.get("authorization", "")
    scheme, _, token = value.partition(" ")
    return token.strip() if scheme.lower() == "bearer" and token.strip() else None


@functools.lru_cache(maxsize=64)
def _kitchen_png(config: StudyConfig, index: int) -> bytes:
    from ..render import draw_world, save_png

    layout = stage_layout(config, config.stages[index])
    frame = draw_world(layout, layout.initial_state(), tile=48)
    with tempfile.TemporaryDirectory() as d:
        path = save_png(Path(d) / "kitchen.png", frame)
        return path.read_bytes()


def create_app(config: StudyConfig | None, data_dir: str | os.PathLike,
               admin_token: str | None = None) -> FastAPI:
    """The study app over ``data_dir`` (None config: the paper's protocol). The admin token
    is ``app.state.study.admin_token`` (random unless given)."""
    study = StudyServer(config or paper_config(), data_dir, admin_token)

    @asynccontextmanager
    async def lifespan(app: FastAPI):
        # What is loaded by now lives as long as the server: keep it out of the collector's
        # full passes, which would otherwise hold up every game loop for tens of ms.
        gc.collect()
        gc.freeze()
        yield
        study.close()

    app = FastAPI(title="overcooked_po study", lifespan=lifespan, docs_url=None,
                  redoc_url=None, openapi_url=None)
    app.state.study = study

    @app.middleware("http")
    async def guard(request: Request, call_next):
        length = request.headers.get("content-length")
        if length is not None and (not length.isdigit() or int(length) > MAX_BODY_BYTES):
            return _error(413, f"request body over {MAX_BODY_BYTES} bytes")
        response = await call_next(request)
        for k, v in _HEADERS.items():
            response.headers.setdefault(k, v)
        return response

    def participant_of(request: Request) -> dict[str, Any] | None:
        token = _bearer(request)
        return study.db.participant_by_token(token) if token else None

    async def body_json(request: Request) -> Any:
        raw = await request.body()
        if len(raw) > MAX_BODY_BYTES:
            raise ProtocolError(f"request body over {MAX_BODY_BYTES} bytes")
        try:
            return json.loads(raw or b"{}")
        except ValueError:
            raise ProtocolError("request body is not valid JSON") from None

    @app.get("/healthz")
    async def healthz() -> dict[str, bool]:
        return {"ok": True}

    @app.get("/")
    async def index() -> Response:
        page = STATIC_DIR / "index.html"
        if not page.is_file():
            return _error(404, "the study client (static/index.html) is not installed")
        return FileResponse(page, media_type="text/html")

    @app.post("/api/join")
    async def join(request: Request) -> Response:
        try:
            body = await body_json(request)
            if not isinstance(body, dict) or set(body) != {"participant"}:
                raise ProtocolError('the body must be {"participant": "<id>"}')
            pid = check_participant(body["participant"])
        except ProtocolError as e:
            return _error(400, str(e))
        known = study.db.participant(pid)
        if known is None:
            token = secrets.token_urlsafe(32)
            if study.db.add_participant(pid, token, secrets.token_hex(4).upper()):
                study.db.log(pid, "join", {"client": request.client.host
                                           if request.client else None})
                return JSONResponse({"token": token, "participant": pid})
        mine = participant_of(request)
        if mine is not None and mine["id"] == pid:
            study.db.log(pid, "rejoin")
            return JSONResponse({"token": _bearer(request), "participant": pid})
        study.db.log(None, "join_refused", {"participant": pid})
        return _error(409, f"participant id {pid!r} is taken; resume from the browser that "
                           "joined with it, or choose another id")

    @app.get("/api/state")
    async def state(request: Request) -> Response:
        p = participant_of(request)
        if p is None:
            return _error(401, "missing or unknown session token")
        s = study.sessions.get(p["id"])
        out = {
            "participant": p["id"],
            "stage_index": p["stage_index"],
            "stages": [st.public() for st in study.config.stages],
            "consent_text": study.config.consent_text,
            "consented": p["consent_at"] is not None,
            "finished": p["finished_at"] is not None,
            "round_in_progress": s is not None and s.round is not None,
        }
        if out["finished"]:
            out["completion_code"] = p["completion_code"]
        return JSONResponse(out)

    @app.post("/api/consent")
    async def consent(request: Request) -> Response:
        p = participant_of(request)
        if p is None:
            return _error(401, "missing or unknown session token")
        study.db.set_consent(p["id"])
        study.db.log(p["id"], "consent")
        return JSONResponse({"ok": True})

    @app.get("/api/kitchen/{stage_index:int}.png")
    async def kitchen(stage_index: int, request: Request) -> Response:
        if participant_of(request) is None:
            return _error(401, "missing or unknown session token")
        if not 0 <= stage_index < len(study.config.stages):
            return _error(404, f"stage {stage_index} does not exist; stages 0.."
                               f"{len(study.config.stages) - 1}")
        png = await asyncio.to_thread(_kitchen_png, study.config, stage_index)
        return Response(png, media_type="image/png")

    @app.websocket("/ws")
    async def ws(websocket: WebSocket) -> None:
        token = websocket.query_params.get("token", "")
        p = study.db.participant_by_token(token) if token else None
        if p is None:
            await websocket.close(code=4401)
            return
        await websocket.accept()
        session = study.session(p["id"])
        conn = await session.attach(websocket)
        try:
            while True:
                message = await websocket.receive()
                if message["type"] == "websocket.disconnect":
                    break
                text = message.get("text")
                if text is None:
                    text = "<binary message>"
                await session.handle(conn, text)
        except (WebSocketDisconnect, RuntimeError):
            pass
        finally:
            await session.detach(conn)

    # -- admin ----------------------------------------------------------------------------
    def admin_refused(request: Request) -> Response | None:
        if study.is_admin(request.query_params.get("token")):
            return None
        study.db.log(None, "admin_refused", {"path": request.url.path})
        return _error(403, "admin pages need ?token=<the admin token printed at start>")

    @app.get("/admin")
    async def admin(request: Request) -> Response:
        refused = admin_refused(request)
        if refused:
            return refused
        return HTMLResponse(_admin_page(study, request.query_params["token"]))

    @app.get("/admin/stats")
    async def admin_stats(request: Request) -> Response:
        return admin_refused(request) or JSONResponse(study.stats())

    @app.get("/admin/data.zip")
    async def data_zip(request: Request) -> Response:
        refused = admin_refused(request)
        if refused:
            return refused
        folder = Path(tempfile.mkdtemp(prefix="study-zip-"))
        study.db.backup(folder / "study.sqlite")
        path = await asyncio.to_thread(_zip_data, study, folder)
        return FileResponse(path, media_type="application/zip", filename="study-data.zip",
                            background=BackgroundTask(shutil.rmtree, folder, True))

    app.mount("/static", StaticFiles(directory=STATIC_DIR, check_dir=False), name="static")
    return app


def _zip_data(study: StudyServer, folder: Path) -> Path:
    """The data folder as a zip: finished and running episodes, a consistent copy of the
    database, the configuration."""
    out = folder / "study-data.zip"
    with zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as z:
        z.write(folder / "study.sqlite", "study.sqlite")
        z.write(study.data / "config.json", "config.json")
        for f in sorted(study.episodes.iterdir()):
            if f.is_file() and f.name.endswith((".jsonl", ".jsonl.gz")):
                try:
                    z.write(f, f"episodes/{f.name}")
                except FileNotFoundError:  # a running file just finalised
                    pass
    return out


def _count(n: int, noun: str) -> str:
    return f"{n} {noun}{'' if n == 1 else 's'}"


def _admin_page(study: StudyServer, token: str) -> str:
    esc = html.escape
    rounds: dict[str, list[dict[str, Any]]] = {}
    for r in study.db.rounds():
        rounds.setdefault(r["participant"], []).append(r)
    n = len(study.config.stages)
    rows = []
    for p in study.db.participants():
        rs = rounds.get(p["id"], [])
        done = sum(r["status"] == "complete" for r in rs)
        bad = [f"{r['stage']} ({r['kitchen']})" for r in rs if r["status"] == "incomplete"]
        live = study.sessions.get(p["id"])
        state = ("finished" if p["finished_at"] else
                 "playing" if live and live.round else
                 "connected" if live and live.conn else "away")
        rows.append(
            f"<tr data-testid='admin-participant'><td>{esc(p['id'])}</td><td>{esc(state)}</td>"
            f"<td>{min(p['stage_index'], n)} / {n}</td><td>{done}</td>"
            f"<td>{esc(', '.join(bad)) or '-'}</td>"
            f"<td>{'yes' if p['consent_at'] else 'no'}</td>"
            f"<td>{esc(p['completion_code']) if p['finished_at'] else ''}</td></tr>")
    stats = study.stats()
    late = (f"tick lateness p99 {stats['lateness_ms_p99']:.1f} ms over {stats['ticks']} ticks"
            if stats["ticks"] else "no ticks played yet")
    link = f"/admin/data.zip?token={esc(token)}"
    return f"""<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>Study admin</title>
<style>
body {{ font: 15px system-ui, sans-serif; margin: 2em; color: #222; }}
table {{ border-collapse: collapse; }} th, td {{ padding: .3em .8em; border-bottom: 1px solid #ccc;
text-align: left; }} th {{ background: #f2f2f2; }} .muted {{ color: #666; }}
</style></head><body>
<h1>Study admin</h1>
<p class="muted">{_count(len(rows), 'participant')}, {_count(stats['live_rounds'], 'round')}
being played,
{esc(late)}. Data folder: {esc(str(study.data))}</p>
<p><a data-testid="admin-download" href="{link}">Download the data folder (zip)</a></p>
<table data-testid="admin-table"><thead><tr><th>Participant</th><th>State</th><th>Stage</th>
<th>Rounds complete</th><th>Incomplete rounds</th><th>Consent</th><th>Completion code</th>
</tr></thead><tbody>
{''.join(rows) or '<tr><td colspan="7">nobody has joined yet</td></tr>'}
</tbody></table></body></html>
"""


class Handle:
    """A server running in a background thread: ``url`` (ends with ``/``), ``admin_token``,
    ``app``, and :meth:`stop`."""

    def __init__(self, server: Any, thread: threading.Thread, url: str, app: FastAPI) -> None:
        self._server = server
        self._thread = thread
        self.url = url
        self.app = app
        self.admin_token: str = app.state.study.admin_token

    @property
    def study(self) -> StudyServer:
        return self.app.state.study

    def stop(self) -> None:
        """Stop serving; rounds in progress are closed as incomplete."""
        self._server.should_exit = True
        self._thread.join(30)

    def __enter__(self) -> Handle:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.stop()


def uvicorn_config(app: FastAPI, host: str, port: int, log_level: str = "warning"):
    """The uvicorn settings the study runs under (WebSocket size limit, no proxy headers)."""
    import uvicorn

    return uvicorn.Config(app, host=host, port=port, log_level=log_level, lifespan="on",
                          ws_max_size=WS_MAX_SIZE, proxy_headers=False, server_header=False,
                          access_log=False)


def run_in_thread(config: StudyConfig | None, data_dir: str | os.PathLike,
                  host: str = "127.0.0.1", port: int = 0,
                  admin_token: str | None = None) -> Handle:
    """Serve the study from a background thread (``port`` 0: a free port) and return once it
    accepts connections."""
    import uvicorn

    app = create_app(config, data_dir, admin_token)
    server = uvicorn.Server(uvicorn_config(app, host, port))
    thread = threading.Thread(target=server.run, name="study-server", daemon=True)
    thread.start()
    deadline = time.monotonic() + 30
    while not server.started:
        if not thread.is_alive() or time.monotonic() > deadline:
            raise OSError(f"the study server did not start on {host}:{port}")
        time.sleep(0.01)
    bound = server.servers[0].sockets[0].getsockname()
    return Handle(server, thread, f"http://{host}:{bound[1]}/", app)
