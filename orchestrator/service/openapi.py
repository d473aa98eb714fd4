"""The OpenAPI document of the daemon: FastAPI's, made exact where FastAPI cannot know.

Two things are added to the generated document: the names the world model knows (robots,
locations, component types, components) as enums of the request fields that must name
them, so a client or a fuzzer reads what a valid goal is; and `/sparql`, whose parameters,
bodies and answers follow the SPARQL 1.1 Protocol rather than a pydantic model. It
validates nothing itself (`goals.py` and `knowledge/endpoint.py` do).
"""

from __future__ import annotations

import warnings
from typing import Any

from fastapi import FastAPI
from fastapi.openapi.utils import get_openapi

from orchestrator.knowledge.result_formats import GRAPH_FORMATS, SOLUTION_FORMATS
from orchestrator.service.goals import WorldCatalog

_GRAPHS_PARAMETERS = [
    {
        "name": name,
        "in": "query",
        "required": False,
        "description": f"{what} of the query's dataset (repeatable); it replaces the query's own FROM clauses. "
        "Only graphs the projection holds (`hist:graph/world`, ...); any other is 400.",
        "schema": {"type": "array", "items": {"type": "string"}},
        "style": "form",
        "explode": True,
    }
    for name, what in (("default-graph-uri", "A default graph"), ("named-graph-uri", "A named graph"))
]
_FORMAT_PARAMETER = {
    "name": "format",
    "in": "query",
    "required": False,
    "description": "A result format by name or media type (json, xml, csv, tsv; turtle, ntriples, rdfxml, "
    "jsonld, n3); it wins over Accept. Also read as `output` and `results`.",
    "schema": {"type": "string"},
}
_QUERY_PARAMETER = {
    "name": "query",
    "in": "query",
    "required": True,
    "description": "A SPARQL 1.1 query (SELECT, ASK, CONSTRUCT or DESCRIBE); amr:, on:, hist:, ... are predeclared.",
    "schema": {"type": "string", "minLength": 1},
}

#: GET /sparql's parameters.
SPARQL_GET: dict[str, Any] = {"parameters": [_QUERY_PARAMETER, *_GRAPHS_PARAMETERS, _FORMAT_PARAMETER]}
#: POST /sparql's parameters and bodies.
SPARQL_POST: dict[str, Any] = {
    "parameters": [*_GRAPHS_PARAMETERS, _FORMAT_PARAMETER],
    "requestBody": {
        "required": True,
        "content": {
            "application/x-www-form-urlencoded": {
                "schema": {
                    "type": "object",
                    "required": ["query"],
                    "properties": {
                        "query": {"type": "string", "minLength": 1},
                        "default-graph-uri": {"type": "array", "items": {"type": "string"}},
                        "named-graph-uri": {"type": "array", "items": {"type": "string"}},
                        "format": {"type": "string"},
                    },
                },
                "encoding": {
                    "default-graph-uri": {"style": "form", "explode": True},
                    "named-graph-uri": {"style": "form", "explode": True},
                },
            },
            "application/sparql-query": {"schema": {"type": "string", "minLength": 1}},
        },
    },
}

_SPARQL_JSON = {
    "type": "object",
    "required": ["head"],
    "properties": {
        "head": {"type": "object"},
        "results": {
            "type": "object",
            "required": ["bindings"],
            "properties": {"bindings": {"type": "array", "items": {"type": "object"}}},
        },
        "boolean": {"type": "boolean"},
    },
}
_TEXT = {"schema": {"type": "string"}}


def _answer_content() -> dict[str, Any]:
    content: dict[str, Any] = {}
    for fmt in (*SOLUTION_FORMATS, *GRAPH_FORMATS):
        if fmt.media_type == "application/sparql-results+json":
            content[fmt.media_type] = {"schema": _SPARQL_JSON}
        elif fmt.media_type == "application/ld+json":
            content[fmt.media_type] = {"schema": {"type": ["array", "object"]}}
        else:
            content[fmt.media_type] = _TEXT
    return content


_SPARQL_RESPONSES: dict[str, Any] = {
    "200": {
        "description": "The answer: SELECT/ASK as SPARQL JSON, XML, CSV or TSV; CONSTRUCT/DESCRIBE as Turtle, "
        "N-Triples, RDF/XML, JSON-LD or N3 (`format`, else Accept with q-values)",
        "content": _answer_content(),
    },
    "400": {"description": "Malformed query, dataset, Accept header or text", "content": {"text/plain": _TEXT}},
    "403": {
        "description": "An update or a SERVICE clause: the endpoint is read-only",
        "content": {"text/plain": _TEXT},
    },
    "406": {"description": "No acceptable format for the answer's kind", "content": {"text/plain": _TEXT}},
    "415": {"description": "A POST body that is neither a form nor a query", "content": {"text/plain": _TEXT}},
    "503": {
        "description": "The query ran out of time, the queue is full (Retry-After) or the endpoint is stopping",
        "headers": {"Retry-After": {"schema": {"type": "integer"}, "required": False}},
        "content": {"text/plain": _TEXT},
    },
}


def _with_enum(schema: dict[str, Any], names: frozenset[str]) -> None:
    """Put `enum` on the string branch of a (possibly optional) string property."""
    branches = schema.get("anyOf", [schema])
    for branch in branches:
        if branch.get("type") == "string":
            branch["enum"] = sorted(names)


def _document(app: FastAPI, catalog: WorldCatalog) -> dict[str, Any]:
    with warnings.catch_warnings():
        # /sparql is one route for two methods; its operation ids are set apart below.
        warnings.filterwarnings("ignore", message="Duplicate Operation ID sparql", category=UserWarning)
        document = get_openapi(
            title=app.title, version=app.version, summary=app.summary, description=app.description, routes=app.routes
        )
    schemas = document.get("components", {}).get("schemas", {})
    enums = {
        "GoalIn": {"robot": catalog.robots},
        "OrderIn": {
            "destination": catalog.locations,
            "component_type": catalog.component_types,
            "component": frozenset(catalog.components),
        },
        "AnswerIn": {"destination": catalog.locations},
    }
    for model, properties in enums.items():
        for name, names in properties.items():
            if model in schemas and names:
                _with_enum(schemas[model]["properties"][name], names)
    if "OrderIn" in schemas and catalog.components:
        # A named component must be of the order's component type.
        by_type: dict[str, list[str]] = {}
        for component, kind in catalog.components.items():
            by_type.setdefault(kind, []).append(component)
        schemas["OrderIn"]["anyOf"] = [
            {
                "properties": {
                    "component_type": {"const": kind},
                    "component": {"anyOf": [{"type": "string", "enum": sorted(names)}, {"type": "null"}]},
                }
            }
            for kind, names in sorted(by_type.items())
        ]
    sparql = document.get("paths", {}).get("/sparql", {})
    for method, operation in sparql.items():
        kept = {k: v for k, v in operation.get("responses", {}).items() if k == "401" or (k, method) == ("413", "post")}
        operation.update(SPARQL_POST if method == "post" else SPARQL_GET)
        operation["operationId"] = f"sparql_{method}"
        operation["responses"] = {**_SPARQL_RESPONSES, **kept}
    return document


def install_openapi(app: FastAPI, catalog: WorldCatalog) -> None:
    """Serve `_document` (built once, on the first request) at /openapi.json."""

    def openapi() -> dict[str, Any]:
        if app.openapi_schema is None:
            app.openapi_schema = _document(app, catalog)
        return app.openapi_schema

    app.openapi = openapi  # type: ignore[method-assign]
