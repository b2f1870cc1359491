"""Validation of tsunamisph against experiments and exact solutions (docs/validation.md).

One module per check (``still_water``, ``dam_break_2d``, ``spheric_test2``, ``alpha``); each has
``main(quick: bool) -> dict`` that runs its cases through :func:`tsunamisph.run.run` into
``validation/results/<check>/``, prints its error numbers, writes them to
``validation/results/<check>/metrics.json`` and draws ``docs/validation/<check>.png``.
``python -m validation.run_all [--only NAME] [--quick]`` runs them all.
"""
