"""The ``run`` stage: check a case file and run the stabilized ISPH solver (Rust core)."""

from tsunamisph.run.api import CaseSummary, load_case, run

__all__ = ["CaseSummary", "load_case", "run"]
