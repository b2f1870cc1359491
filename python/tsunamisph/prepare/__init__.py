"""Stage ``prepare``: GIS data -> terrain/building STL -> particle model (docs/prepare.md).

From Python::

    from tsunamisph.prepare import prepare
    report = prepare("cases/prepare_merewether.toml", "out/merewether")
"""

from __future__ import annotations


def prepare(*args, **kwargs):
    """See :func:`tsunamisph.prepare.pipeline.prepare` (imported lazily: GIS extras)."""
    from tsunamisph.prepare.pipeline import prepare as _prepare

    return _prepare(*args, **kwargs)


__all__ = ["prepare"]
