"""The report: one self-contained HTML file for a run folder, to open offline and forward
(docs/report.md).

- :mod:`.runfolder` checks and reads the run folder (summary.json, case.toml, the model).
- :mod:`.facts` the run's facts and warnings; :mod:`.tables` the building-load and
  evacuation-site tables; :mod:`.plots` the probe and gauge plots; :mod:`.images` the pictures;
  :mod:`.scene` the glTF scene and the vendored three.js of the 3D view.
- :mod:`.page` puts them into ``templates/report.html.j2`` with ``static/`` (style, table
  sorting, the 3D view); :mod:`.cli` is ``tsunamisph report``.
"""

from __future__ import annotations

from pathlib import Path

__all__ = ["write_report"]


def write_report(run_dir: str | Path, out: str | Path | None = None) -> Path:
    """See :func:`tsunamisph.report.page.write_report` (imported on first use: matplotlib and
    jinja2 would otherwise load with every CLI sub-command)."""
    from tsunamisph.report.page import write_report as _write_report

    return _write_report(run_dir, out)
