"""The ``run`` stage: check a case file and run the stabilized ISPH solver (Rust core)."""

from tsunamisph.run.api import CaseSummary, load_case, prepare_case, run
from tsunamisph.run.prepared import PreparedModel

__all__ = ["CaseSummary", "PreparedModel", "load_case", "prepare_case", "run"]
