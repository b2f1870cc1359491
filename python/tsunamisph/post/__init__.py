"""The post stage: hazard products of a run folder (docs/post.md).

``post_run(DIR)`` reads the run folder (``case.toml`` -> ``[model].path``, ``DIR/hazard/*``,
``probes.csv``) and writes ``DIR/post/``: GeoTIFFs and PNG maps of the hazard grids, the
per-building table (GeoJSON + CSV), the gauges' time series and the evacuation-site table.
"""

from tsunamisph.post.api import post_run

__all__ = ["post_run"]
