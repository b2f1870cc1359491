"""The post stage: hazard products of a run folder (docs/post.md).

``post_run(DIR)`` reads the run folder (``case.toml`` -> ``[model].path``, ``DIR/hazard/*``,
``probes.csv``) and writes ``DIR/post/``: GeoTIFFs and PNG maps of the hazard grids, the
per-building table (GeoJSON + CSV), the gauges' time series and the evacuation-site table.
"""

from __future__ import annotations

from typing import Any

__all__ = ["post_run"]


def post_run(*args: Any, **kwargs: Any) -> Any:
    """See :func:`tsunamisph.post.api.post_run` (imported on first use: matplotlib and rasterio
    would otherwise load with every CLI sub-command)."""
    from tsunamisph.post.api import post_run as _post_run

    return _post_run(*args, **kwargs)
