"""Fast check of a violent flow: the closed-tank 2D dam break at a coarse spacing.

Geometry A of validation/violent_2d.py (cases/dam_break_closed_2d.toml: the dam_break_2d column,
L = 0.146 m wide and H = 2L high, in its 4L tank with a roof at 2H) at H/dx = 40 to
t sqrt(g/H) = 8 (1.38 s): the front hits the far wall at t sqrt(g/H) ~ 1.5, runs up it, overturns
and falls back. Asserted, with the definitions of validation/violent_2d.py (``analyse``):

- the run completes (no blow-up);
- max |volume drift| < 1 %;
- u_max after the first impact < 4 sqrt(g H) (6.8 m/s; the front runs at about 2 sqrt(g H)).

The interior compresses for a while after the impact; without the position correction of
compressed water (numerics.position_correction = 0) |volume drift| reaches 1.4 % at
t sqrt(g/H) ~ 6 and this bound fails (docs/validation/violent-flows.md). One run of about 25 s
on 2 cores for both tests.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

from validation.violent_2d import GEOMETRIES, U_BOUND, analyse, time_unit  # noqa: E402

from validation import common  # noqa: E402

N = 40
TAU_END = 8.0


@pytest.fixture(scope="module")
def closed_tank(tmp_path_factory):
    """The run (once for the module) and its analysis."""
    pytest.importorskip("tsunamisph._core")
    pytest.importorskip("meshio")
    from tsunamisph.run import run

    geom = GEOMETRIES["A"]
    out = tmp_path_factory.mktemp("violent") / "run"
    summary = run(
        common.CASES / geom.case,
        out,
        spacing=geom.H / N,
        t_end=TAU_END * time_unit(geom),
        threads=2,
    )
    return summary, analyse(out, geom, N)


def test_closed_tank_dam_break_completes_with_bounded_speeds(closed_tank):
    summary, m = closed_tank
    assert m["tau_impact"] < 2.5, f"no impact on the far wall: {m['tau_impact']}"
    assert summary["status"] == "completed", f"{summary['status']}: {summary['message']}"
    assert m["u_max_after_impact_over_U"] < U_BOUND, (
        f"u_max after the impact {m['u_max_after_impact_over_U']:.2f} sqrt(gH) at t sqrt(g/H) "
        f"= {m['tau_u_max_after_impact']:.2f}"
    )


def test_closed_tank_dam_break_keeps_its_volume(closed_tank):
    _, m = closed_tank
    assert m["volume_drift_maxabs"] < 0.01, f"|volume drift| max {m['volume_drift_maxabs']:.4f}"
