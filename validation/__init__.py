"""Validation of tsunamisph against experiments and exact solutions (docs/validation.md).

One module per check (``still_water``, ``dam_break_2d``, ``spheric_test2``, ``alpha``,
``violent_2d``, ``demo_long``; ``ppe_tolerance`` apart); each has ``main(quick: bool) -> dict``
that runs its cases through :func:`tsunamisph.run.run` into ``validation/results/<check>/``,
prints its error numbers, writes them to ``validation/results/<check>/metrics.json`` and draws
``docs/validation/<check>*.png``. ``python -m validation.run_all [--only NAME] [--quick]`` runs
them all; ``python -m validation.report --write`` turns the metrics into the tables of
docs/validation/*.md.
"""
