"""The daemon: HTTP API, the mission worker loop and their configuration (`amrorch serve`).

`Daemon(load_config(...)).serve()` runs it; `create_app` builds the API alone.
It is a shell over the public API of the other packages: no decisions here.
"""

from orchestrator.service.config import ServiceConfig, load_config

__all__ = ["ServiceConfig", "load_config"]
