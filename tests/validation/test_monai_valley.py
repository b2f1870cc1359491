"""The pure functions of validation/monai_valley.py on arrays with known answers: the first
trough and the main peak of a gauge record, its first wetting, and the run-up from a hazard map
and its ground."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

from validation import monai_valley as mv  # noqa: E402


def test_trough_is_the_minimum_before_the_main_peak_not_after():
    # A withdrawal to -2 at t = 1, the crest +3 at t = 2, a deeper trough -5 after it at t = 3:
    # the first trough is the one before the peak.
    t = np.linspace(0.0, 4.0, 401)
    eta = -2.0 * np.exp(-(((t - 1.0) / 0.1) ** 2)) + 3.0 * np.exp(-(((t - 2.0) / 0.1) ** 2))
    eta -= 5.0 * np.exp(-(((t - 3.0) / 0.1) ** 2))
    m = mv.trough_and_peak(t, eta)
    assert m["peak"] == pytest.approx(3.0, abs=1e-6)
    assert m["peak_t"] == pytest.approx(2.0, abs=1e-9)
    assert m["trough"] == pytest.approx(-2.0, abs=1e-3)
    assert m["trough_t"] == pytest.approx(1.0, abs=1e-9)


def test_peak_at_the_first_sample_has_no_trough():
    m = mv.trough_and_peak(np.array([0.0, 1.0, 2.0]), np.array([1.0, 0.0, -1.0]))
    assert (m["peak"], m["peak_t"]) == (1.0, 0.0)
    assert math.isnan(m["trough"]) and math.isnan(m["trough_t"])


def test_first_wetting_of_a_dry_gauge_reading_its_ground():
    t = np.arange(0.0, 1.0, 0.1)
    eta = np.full_like(t, -0.012)  # dry: reads its ground
    eta[6:] = -0.012 + np.array([0.004, 0.006, 0.02, 0.0])
    assert mv.first_wetting(t, eta, 0.005) == pytest.approx(0.7)
    assert math.isnan(mv.first_wetting(t, np.full_like(t, -0.012), 0.005))


def test_gauge_metrics_keeps_the_raw_and_the_mean_signal_apart():
    t = np.arange(0.0, 2.0, 0.002)
    eta = np.zeros_like(t)
    eta[500] = 0.01  # one step's spike at t = 1: the raw peak, flattened by the 0.1 s mean
    m = mv.gauge_metrics(t, eta, 0.005)
    assert m["peak"] == pytest.approx(0.01)
    assert m["peak_t"] == pytest.approx(1.0)
    assert m["peak_mean"] == pytest.approx(0.01 * 0.002 / mv.SMOOTH, rel=1e-6)


def test_runup_is_the_highest_wet_ground_above_still_water():
    grid = {"origin": [-0.025, -0.025], "cell_size": 0.05, "nx": 6, "ny": 4}
    x, y = mv.cell_centres(grid)
    assert x == pytest.approx([0.0, 0.05, 0.1, 0.15, 0.2, 0.25])
    assert y == pytest.approx([0.0, 0.05, 0.1, 0.15])
    ground = np.tile(np.linspace(-0.02, 0.08, 6), (4, 1))  # rising with x: 0.04 at x = 0.15
    depth = np.zeros_like(ground)
    depth[:, :3] = 0.02  # wet up to x = 0.1 everywhere (ground 0.02 there)
    depth[1, 3] = 0.01  # row y = 0.05 reaches x = 0.15 (ground 0.04)
    depth[3, 5] = 0.004  # below the threshold: dry
    ground[2, 4] = np.nan  # no data
    depth[2, 4] = 0.5
    r = mv.runup(ground, depth, x, y, 0.005)
    assert r == pytest.approx({"z": 0.04, "x": 0.15, "y": 0.05, "cells": 4 + 1})
    boxed = mv.runup(ground, depth, x, y, 0.005, box=(0.0, 0.12, 0.08, 0.2))
    assert boxed == pytest.approx({"z": 0.02, "x": 0.1, "y": 0.1, "cells": 2})
    dry = mv.runup(ground, np.zeros_like(ground), x, y, 0.005)
    assert dry["cells"] == 0 and math.isnan(dry["z"])


def test_cell_at_holds_the_point():
    grid = {"origin": [-0.025, -0.025], "cell_size": 0.05, "nx": 111, "ny": 69}
    j, i = mv.cell_at(grid, 4.521, 1.196)
    x, y = mv.cell_centres(grid)
    assert abs(x[i] - 4.521) <= 0.025 and abs(y[j] - 1.196) <= 0.025
    assert mv.cell_at(grid, 0.024, 0.026) == (1, 0)


def test_a_constant_record_peaks_at_its_first_sample_even_after_rounding():
    t = np.linspace(0.0, 1.0, 11)
    eta = np.full_like(t, -0.003)
    eta[7] += 1e-18
    m = mv.trough_and_peak(t, eta)
    assert m["peak_t"] == 0.0 and math.isnan(m["trough"])
    eta[7] += 1e-6  # a real rise is not constant
    assert mv.trough_and_peak(t, eta)["peak_t"] == pytest.approx(0.7)


def test_runup_after_a_time_keeps_only_the_cells_first_wet_then():
    x, y = np.array([0.0, 0.05, 0.1]), np.array([0.0])
    ground = np.array([[0.01, 0.03, 0.02]])
    depth = np.full_like(ground, 0.02)
    arrival = np.array([[13.0, 4.0, 15.0]])  # the highest cell was wet early
    r = mv.runup(ground, depth, x, y, 0.005, arrival=arrival)
    assert r == pytest.approx({"z": 0.03, "x": 0.05, "y": 0.0, "cells": 3, "arrival_t": 4.0})
    late = mv.runup(ground, depth, x, y, 0.005, arrival=arrival, after=12.25)
    assert late == pytest.approx({"z": 0.02, "x": 0.1, "y": 0.0, "cells": 2, "arrival_t": 15.0})
