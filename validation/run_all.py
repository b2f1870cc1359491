"""Run the validation checks: ``python -m validation.run_all [--only NAME] [--quick]``.

``--quick`` runs every check at its coarsest setting (a smoke check of the pipeline, not a
validation). Results go to validation/results/<check>/ (metrics.json) and docs/validation/*.png;
with ``--quick`` to validation/results/quick/<check>/ and validation/results/quick/plots/.
"""

from __future__ import annotations

import argparse
import importlib
import time
import traceback

CHECKS = [
    "still_water",
    "dam_break_2d",
    "spheric_test2",
    "alpha",
    "violent_2d",
    "demo_long",
    "solitary_runup",
    "monai_valley",
]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m validation.run_all", description=__doc__)
    ap.add_argument("--only", choices=CHECKS, action="append", help="run only this check")
    ap.add_argument("--quick", action="store_true", help="coarsest setting, smoke check")
    args = ap.parse_args(argv)
    if args.quick:
        # Smoke runs must not overwrite the validation results and plots: redirect them before
        # the check modules import the paths.
        from validation import common

        common.RESULTS = common.RESULTS / "quick"
        common.PLOTS = common.RESULTS / "plots"
    failed = []
    for name in args.only or CHECKS:
        t0 = time.time()
        print(f"== {name}{' (quick)' if args.quick else ''}", flush=True)
        try:
            importlib.import_module(f"validation.{name}").main(quick=args.quick)
        except KeyboardInterrupt:
            raise
        except BaseException:  # noqa: BLE001 - a failed check (even a Rust panic) must not stop the others
            traceback.print_exc()
            failed.append(name)
            print(f"== {name} FAILED after {time.time() - t0:.0f} s", flush=True)
            continue
        print(f"== {name} finished in {time.time() - t0:.0f} s", flush=True)
    if failed:
        print(f"failed checks: {', '.join(failed)}", flush=True)
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())
