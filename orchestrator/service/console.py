"""The operator console: its static pages at `/console/` (`/` leads there) and the few read-only routes
only a screen needs (the map image and frame, the world model's names, the query examples, a timeline).

The pages are plain HTML, CSS and ES modules under `console/` with their libraries vendored
(`console/vendor/`, each with its version and licence): nothing is built or fetched at run
time. The pages carry no data, so they load without the token; every call they make goes
through the API and its bearer-token guard like any client's. It decides nothing.
"""

# No `from __future__ import annotations`: the routes' path parameters take a length known only at call.
import functools
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

from fastapi import FastAPI
from fastapi import Path as PathParam
from fastapi.responses import JSONResponse, RedirectResponse, Response
from starlette.staticfiles import StaticFiles

from orchestrator.audit import mission_timeline
from orchestrator.errors import OrchestratorError
from orchestrator.resources import data_path
from orchestrator.service.schemas import CatalogOut, MapOut, QueryExampleOut, TimelineOut, errors
from orchestrator.service.world_map import MapImage, load_map_image, map_json

if TYPE_CHECKING:
    from orchestrator.service.app import ServiceState

#: Where the pages are served; open without a token (guards.OPEN_PREFIXES).
CONSOLE_PREFIX = "/console"
ASSETS = Path(__file__).resolve().parent / "console"


def query_examples() -> list[dict[str, str]]:
    """The example queries of docs/queries: name, the first comment line as title, the text."""
    out = []
    folder = data_path("queries")
    for path in sorted(folder.glob("*.rq")):
        text = path.read_text(encoding="utf-8")
        first = next((line for line in text.splitlines() if line.startswith("#")), "# " + path.stem)
        out.append({"name": path.stem, "title": first.lstrip("# ").strip(), "query": text})
    return out


def install_console(app: FastAPI, service: "ServiceState", *, mission_id_length: int, guarded: tuple[int, ...]) -> None:
    """Serve the console and its routes on `app`."""

    @functools.cache
    def scenario_map() -> MapImage | None:
        scenario = None if service.fleet is None else service.fleet.scenario
        if not scenario:
            return None
        from sim.scenario import load_scenario

        try:
            return load_map_image(Path(load_scenario(scenario).map_file))
        except (OrchestratorError, OSError):
            return None

    def no_map() -> JSONResponse:
        return JSONResponse({"detail": "this daemon hosts no world with a map (fleet.source)"}, status_code=404)

    @app.get("/", include_in_schema=False)
    def root() -> RedirectResponse:
        return RedirectResponse(f"{CONSOLE_PREFIX}/", status_code=307)

    @app.get("/world/map", response_model=MapOut, responses=errors(*guarded, 404))
    def world_map():
        """The scenario's map frame (metres per pixel, origin) and the world model's locations on it."""
        image = scenario_map()
        if image is None:
            return no_map()
        catalog = service.catalog
        places = {n: (catalog.location_kinds[n], *catalog.coordinates[n]) for n in catalog.locations}
        return map_json(image, places)

    @app.get(
        "/world/map.png",
        response_class=Response,
        responses={
            200: {
                "description": "The scenario's occupancy map",
                "content": {"image/png": {"schema": {"type": "string", "format": "binary"}}},
            },
            **errors(*guarded, 404),
        },
    )
    def world_map_png():
        """The scenario's occupancy map as a PNG (north up; see /world/map for its frame)."""
        image = scenario_map()
        if image is None:
            return no_map()
        return Response(image.png, media_type="image/png", headers={"Cache-Control": "max-age=3600"})

    @app.get("/world/catalog", response_model=CatalogOut, responses=errors(*guarded))
    def world_catalog() -> dict[str, Any]:
        """The names a goal may use (robots, locations, component types, components), from the world model
        as the log has it now."""
        catalog = service.catalog
        catalog.refresh()
        return {
            "robots": sorted(catalog.robots),
            "locations": [{"name": n, "kind": catalog.location_kinds[n]} for n in sorted(catalog.locations)],
            "component_types": sorted(catalog.component_types),
            "components": [
                {"name": name, "type": kind, "location": fact.location if (fact := catalog.facts.get(name)) else None}
                for name, kind in sorted(catalog.components.items())
            ],
        }

    @app.get("/sparql/examples", response_model=list[QueryExampleOut], responses=errors(*guarded))
    def sparql_examples() -> list[dict[str, str]]:
        """The example queries over the history (docs/queries)."""
        return query_examples()

    @app.get("/missions/{mission_id}/timeline", response_model=TimelineOut, responses=errors(*guarded, 404, 422))
    def timeline(mission_id: Annotated[str, PathParam(min_length=1, max_length=mission_id_length)]):
        """The mission's audit (`amrorch audit`): one sentence per step that matters, and its tick count."""
        if not service.store.stream_version(f"mission-{mission_id}"):
            return JSONResponse({"detail": f"no mission {mission_id[:64]!r}"}, status_code=404)
        entries, ticks = mission_timeline(service.store, mission_id)
        return {
            "ticks": ticks,
            "entries": [
                {"position": e.position, "sim_time": e.sim_time, "recorded_at": e.recorded_at, "kind": e.kind,
                 "text": e.text}
                for e in entries
            ],
        }  # fmt: skip

    app.mount(CONSOLE_PREFIX, StaticFiles(directory=ASSETS, html=True), name="console")


__all__ = ["ASSETS", "CONSOLE_PREFIX", "install_console", "query_examples"]
