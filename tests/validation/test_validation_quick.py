"""Fast check against experiment: the 2D dam-break surge front at a coarse spacing.

Runs cases/dam_break_2d.toml at dx = L/20 (L = 0.146 m) for 0.2 s (T = t sqrt(2g/L) = 2.3) in a
tank lengthened to 6L (as validation/dam_break_2d.py does) and compares the front Z/L at the
Koshizuka & Oka (1996) point T = 1.935, Z/L = 2.241 (../shared/data/dambreak/ko_data_pysph.txt).
Tolerance: |Z_sim - Z_exp| / Z_exp <= 25 %. The known bias is that the front runs ahead
(docs/validation/dam-break-2d.md: +9.5 to +13.5 % at this spacing). Runs in about 10-20 s on 2
cores.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

from validation.dam_break_2d import TANK_X, L, front  # noqa: E402

from validation import common  # noqa: E402

T_EXP, Z_EXP = 1.935, 2.241
TOLERANCE = 0.25


def test_dam_break_front_near_koshizuka_oka(tmp_path):
    pytest.importorskip("tsunamisph._core")
    from tsunamisph.run import run

    ref = common.shared_data() / "dambreak" / "ko_data_pysph.txt"
    if not ref.is_file():
        pytest.skip(f"experiment data not found: {ref}")
    data = np.loadtxt(ref, comments="#")
    assert np.any(np.isclose(data[:, 0], T_EXP) & np.isclose(data[:, 1], Z_EXP))

    text = (common.CASES / "dam_break_2d.toml").read_text()
    text = common.set_keys(text, "", {"output_interval": 0.01})
    text = common.set_keys(text, "tank", {"max": [TANK_X, 0.438]})
    case = tmp_path / "dam_break_2d.toml"
    case.write_text(text)
    dx = L / 20
    summary = run(case, tmp_path / "run", spacing=dx, t_end=0.2, threads=2)
    assert summary["status"] == "completed"

    t, z = front(tmp_path / "run", dx)
    assert t[-1] >= T_EXP
    z_sim = float(np.interp(T_EXP, t, z))
    rel = (z_sim - Z_EXP) / Z_EXP
    assert abs(rel) <= TOLERANCE, f"front Z/L = {z_sim:.3f} vs {Z_EXP} ({100 * rel:+.1f} %)"
