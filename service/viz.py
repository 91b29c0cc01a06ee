"""The browser views (issue 16): ``GET /viz`` (a scene, its forecast, Tail Index and metrics;
``model/viz_assets``, which ``saml plot --html`` inlines into one file) and ``GET /viz/tail``
(the tail-event table, ``service/static``), static files with no build step and nothing loaded from elsewhere (a ``Content-Security-Policy`` of ``'self'`` says so to
the browser). ``/viz/examples`` lists the ``examples/*.json`` requests of a source checkout.
"""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

from fastapi import FastAPI
from fastapi.responses import FileResponse, JSONResponse, Response

import model.viz_assets as _viz_assets

STATIC = Path(__file__).resolve().parent / "static"  # the tail-event table
SHARED = Path(_viz_assets.__file__).resolve().parent  # the forecast view, shared with saml plot --html
EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
ASSETS = {"viz.js": "text/javascript", "tail.js": "text/javascript", "viz.css": "text/css"}
EXAMPLE_NAME = re.compile(r"^[A-Za-z0-9_\-]+\.json$")
CSP = "default-src 'self'; img-src 'self' data:; style-src 'self' 'unsafe-inline'; frame-ancestors 'none'"


def _page(path: Path) -> FileResponse:
    return FileResponse(path, media_type="text/html", headers={"Content-Security-Policy": CSP})


def _examples() -> list[str]:
    if not EXAMPLES.is_dir():
        return []
    return sorted(p.name for p in EXAMPLES.glob("*.json") if EXAMPLE_NAME.match(p.name))


def add_viz_routes(app: FastAPI, grafana_url: str | None) -> None:
    @app.get("/viz", include_in_schema=False)
    async def viz() -> FileResponse:
        return _page(SHARED / "viz.html")

    @app.get("/viz/tail", include_in_schema=False)
    async def viz_tail() -> FileResponse:
        return _page(STATIC / "tail.html")

    @app.get("/viz/static/{name}", include_in_schema=False)
    async def asset(name: str) -> Response:
        if name not in ASSETS:
            return JSONResponse({"error": "not_found", "message": f"no asset {name!r}", "detail": []}, 404)
        return FileResponse((STATIC if name == "tail.js" else SHARED) / name, media_type=ASSETS[name])

    @app.get("/viz/config", include_in_schema=False)
    async def config() -> dict[str, Any]:
        return {"grafana_url": grafana_url}

    @app.get("/viz/examples", include_in_schema=False)
    async def examples() -> dict[str, list[str]]:
        return {"examples": _examples()}

    @app.get("/viz/examples/{name}", include_in_schema=False)
    async def example(name: str) -> Response:
        if name not in _examples():
            return JSONResponse({"error": "not_found", "message": f"no example {name!r}", "detail": []}, 404)
        return JSONResponse(json.loads((EXAMPLES / name).read_text()))
