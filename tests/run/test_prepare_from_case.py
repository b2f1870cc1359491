"""A case that names its prepare configuration (`[model] prepare`): `run` prepares it into
`<out>/prepare/`, reuses that folder while the configuration, its DEM and the package version are
unchanged, prepares again when one of them changes, and refuses bad input before preparing.

The model is a laboratory DEM (crs = "local", an ESRI ASCII grid without a .prj) of 8 x 6 cells
of 0.05 m, a slope from z = -0.12 m to 0 under still water at z = 0, walls on three sides: about
400 particles, a few steps of 2 ms.
"""

from __future__ import annotations

import json
import tomllib

import numpy as np
import pytest

pytest.importorskip("tsunamisph._core")
pytest.importorskip("rasterio")

from tsunamisph.errors import InputError  # noqa: E402
from tsunamisph.run import load_case, prepare_case, run  # noqa: E402
from tsunamisph.run import prepared as prepared_mod  # noqa: E402

H, NX, NY = 0.05, 8, 6

CONFIG = f"""\
spacing = {H}
crs = "local"

[region]
crs = "local"
bbox = [0.0, 0.0, {NX * H}, {NY * H}]

[terrain]
files = ["lab.asc"]

[boundary]
side_walls = ["x_max", "y_min", "y_max"]
side_wall_top = 0.1

[[water.bodies]]
kind = "still"
surface_elevation = 0.0

[output]
preview = false
building_files = false
"""

CASE = f"""\
name = "lab"
dimension = 3
spacing = {H}
end_time = 0.02
output_interval = 0.004

[model]
prepare = "prepare_lab.toml"

[run]
checkpoint_every_steps = 1
"""


def write_dem(path, slope: float = 0.3) -> None:
    """z = -0.12 + slope x at the pixel centres (first row the northernmost)."""
    xc = (np.arange(NX) + 0.5) * H
    rows = np.repeat((-0.12 + slope * xc)[None, :], NY, axis=0)
    head = f"ncols {NX}\nnrows {NY}\nxllcorner 0.0\nyllcorner 0.0\ncellsize {H}\n"
    head += "NODATA_value -9999\n"
    path.write_text(head + "\n".join(" ".join(f"{v:.6f}" for v in r) for r in rows) + "\n")


@pytest.fixture
def lab(tmp_path):
    """(case file, run folder) of the lab case, its configuration and DEM beside it."""
    write_dem(tmp_path / "lab.asc")
    (tmp_path / "prepare_lab.toml").write_text(CONFIG)
    case = tmp_path / "case.toml"
    case.write_text(CASE)
    return case, tmp_path / "run"


def stamps(folder):
    """Modification times (ns) of the key file and of model.json."""
    return [(folder / f).stat().st_mtime_ns for f in ("prepare_key.json", "model/model.json")]


def test_run_prepares_once_and_reuses_the_folder(lab):
    case, out = lab
    first = prepare_case(case, out)
    folder = out / "prepare"
    assert first.folder == folder and not first.reused
    assert first.config == (case.parent / "prepare_lab.toml").resolve()
    key = json.loads((folder / "prepare_key.json").read_text())
    assert key["key"] == first.key
    assert [e["path"] for e in key["inputs"]] == [str((case.parent / "lab.asc").resolve())]
    assert json.loads((folder / "model" / "model.json").read_text())["crs"] == "local"
    summary = run(case, out, prepared=first)
    assert summary["status"] == "completed" and summary["steps"] >= 2
    assert summary["n_fluid"] > 0 and summary["n_fluid"] + summary["n_wall"] < 1000
    # The run's case.toml names the prepared folder as its path, and no prepare any more.
    stored = tomllib.loads((out / "case.toml").read_text())["model"]
    assert stored["path"] == str(folder.resolve()) and "prepare" not in stored
    before = stamps(folder)

    # A second run on unchanged inputs takes the folder as it is.
    again = prepare_case(case, out)
    assert again.reused and again.key == first.key and "not prepared again" in again.describe()
    assert run(case, out)["status"] == "completed"
    assert stamps(folder) == before


def test_a_changed_dem_or_configuration_prepares_again(lab):
    case, out = lab
    first = prepare_case(case, out)
    ground = np.load(out / "prepare" / "model" / "ground.npy")

    write_dem(case.parent / "lab.asc", slope=0.25)
    second = prepare_case(case, out)
    assert not second.reused and second.key != first.key
    assert not np.allclose(np.load(out / "prepare" / "model" / "ground.npy"), ground)
    assert json.loads((out / "prepare" / "prepare_key.json").read_text())["key"] == second.key

    config = case.parent / "prepare_lab.toml"
    config.write_text(config.read_text().replace("side_wall_top = 0.1", "side_wall_top = 0.15"))
    third = prepare_case(case, out)
    assert not third.reused and third.key not in (first.key, second.key)
    # Nothing but the prepared folder is left in the run folder (no temporary folders).
    assert sorted(p.name for p in out.iterdir()) == ["prepare"]


def test_the_key_follows_the_package_version(lab, monkeypatch):
    from tsunamisph.prepare.config import load_config

    case, _ = lab
    config = case.parent / "prepare_lab.toml"
    key = prepared_mod.key_record(config, load_config(config))["key"]
    assert prepared_mod.key_record(config, load_config(config))["key"] == key
    monkeypatch.setattr(prepared_mod, "__version__", "99.0.0")
    assert prepared_mod.key_record(config, load_config(config))["key"] != key


def test_a_resumed_run_keeps_its_model(lab):
    case, out = lab
    assert run(case, out)["status"] == "completed"
    before = stamps(out / "prepare")
    write_dem(case.parent / "lab.asc", slope=0.25)  # would prepare again for a new run
    summary = run(None, out, resume=True, t_end=0.04)
    assert summary["status"] == "completed" and summary["simulated_seconds"] == pytest.approx(0.04)
    assert stamps(out / "prepare") == before


def _edit(text: str, old: str, new: str) -> str:
    assert old in text, old
    return text.replace(old, new, 1)


# (id, case text, configuration text, file named, fragments of the message)
BAD = [
    (
        "missing_configuration",
        _edit(CASE, "prepare_lab.toml", "nowhere.toml"),
        CONFIG,
        "case.toml",
        ["model.prepare", "nowhere.toml does not exist", "relative to the case file"],
    ),
    (
        "configuration_with_an_unknown_key",
        CASE,
        _edit(CONFIG, "[boundary]\n", "[boundary]\nlayer = 3\n"),
        "prepare_lab.toml",
        ["boundary.layer", "unknown key"],
    ),
    (
        "path_and_prepare",
        _edit(CASE, "[model]\n", '[model]\npath = "prepared"\n'),
        CONFIG,
        "case.toml",
        ["model: gives both path", "keep one of them"],
    ),
    (
        "neither_path_nor_prepare",
        _edit(CASE, 'prepare = "prepare_lab.toml"', "fluid = true"),
        CONFIG,
        "case.toml",
        ["model: names no model: it needs path or prepare"],
    ),
    (
        "spacing_of_another_model",
        _edit(CASE, f"spacing = {H}", "spacing = 0.04"),
        CONFIG,
        "case.toml",
        ["spacing: is 0.04 m", "has spacing = 0.05 m", "set spacing = 0.05"],
    ),
    (
        "bad_case_number",
        _edit(CASE, "end_time = 0.02", "end_time = -1.0"),
        CONFIG,
        "case.toml",
        ["end_time", "positive"],
    ),
]


@pytest.mark.parametrize(
    ("case_text", "config_text", "named", "fragments"),
    [b[1:] for b in BAD],
    ids=[b[0] for b in BAD],
)
def test_bad_input_is_refused_before_preparing(tmp_path, case_text, config_text, named, fragments):
    write_dem(tmp_path / "lab.asc")
    (tmp_path / "prepare_lab.toml").write_text(config_text)
    case = tmp_path / "case.toml"
    case.write_text(case_text)
    out = tmp_path / "run"
    with pytest.raises(InputError) as err:
        prepare_case(case, out)
    text = str(err.value)
    assert text.startswith(str(tmp_path / named)), text
    for f in fragments:
        assert f in text, (f, text)
    assert not (out / "prepare").exists()


def test_the_solver_alone_refuses_an_unprepared_case(lab):
    case, _ = lab
    with pytest.raises(InputError) as err:
        load_case(case)
    assert "model.prepare" in str(err.value) and "tsunamisph run" in str(err.value)


def test_cli_refuses_a_missing_configuration_in_one_line(run_cli, tmp_path):
    write_dem(tmp_path / "lab.asc")
    case = tmp_path / "case.toml"
    case.write_text(_edit(CASE, "prepare_lab.toml", "nowhere.toml"))
    r = run_cli("run", case, "--out", tmp_path / "run")
    assert r.returncode == 2, r.stderr
    assert "model.prepare" in r.stderr and "does not exist" in r.stderr
    assert "Traceback" not in r.stderr and not (tmp_path / "run").exists()


def test_cli_runs_on_the_prepared_folder_and_posts_in_the_local_frame(run_cli, lab):
    import rasterio

    case, out = lab
    first = prepare_case(case, out)
    r = run_cli("run", case, "--out", out)
    assert r.returncode == 0, r.stderr
    assert f"model {out / 'prepare'} (key {first.key[:12]})" in r.stderr
    assert "not prepared again" in r.stderr and "completed" in r.stderr
    # post ran at the end, on a model in the laboratory frame: rasters without a CRS.
    with rasterio.open(out / "post" / "max_depth.tif") as ds:
        assert ds.crs is None and ds.tags()["frame"].startswith("local metres")
    assert "crs" not in json.loads((out / "post" / "buildings.geojson").read_text())


def test_cli_refuses_a_bad_thread_count_before_preparing(run_cli, lab):
    case, out = lab
    r = run_cli("run", case, "--out", out, "--threads", "0")
    assert r.returncode == 2 and "--threads: must be at least 1" in r.stderr, r.stderr
    assert not out.exists()
