"""Bad input gives one clear line (exit 2) before any work; never a traceback."""

from __future__ import annotations

import pytest
from render_helpers import run_cli


def _one_line_error(capsys) -> str:
    err = capsys.readouterr().err
    assert "Traceback" not in err
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("error:"), err
    return " ".join(err.split())


def test_missing_folder(tmp_path, monkeypatch, capsys):
    assert run_cli([str(tmp_path / "nope")], monkeypatch) == 2
    assert "run folder does not exist" in _one_line_error(capsys)


def test_folder_without_snapshot_index(tmp_path, monkeypatch, capsys):
    assert run_cli([str(tmp_path)], monkeypatch) == 2
    assert "particles.pvd" in _one_line_error(capsys)


def test_index_without_snapshots(tmp_path, monkeypatch, capsys):
    (tmp_path / "particles.pvd").write_text(
        '<?xml version="1.0"?><VTKFile type="Collection"><Collection/></VTKFile>'
    )
    assert run_cli([str(tmp_path)], monkeypatch) == 2
    assert "lists no snapshot" in _one_line_error(capsys)


def test_listed_snapshot_missing(town_run, monkeypatch, capsys):
    (town_run / "snapshots" / "snap_000001.vtu").unlink()
    assert run_cli([str(town_run)], monkeypatch) == 2
    assert "snap_000001.vtu" in _one_line_error(capsys)
    assert not (town_run / "render").exists(), "work started before the checks"


def test_snapshot_without_pressure(tmp_path, monkeypatch, capsys):
    import numpy as np
    import pyvista as pv
    from render_fixtures import write_pvd

    grid = pv.PolyData(np.zeros((3, 3))).cast_to_unstructured_grid()
    grid.point_data["kind"] = np.zeros(3, dtype=np.uint8)
    (tmp_path / "snapshots").mkdir()
    grid.save(tmp_path / "snapshots" / "snap_000000.vtu")
    write_pvd(tmp_path, [(0.0, "snapshots/snap_000000.vtu")])
    assert run_cli([str(tmp_path), "--what", "contour"], monkeypatch) == 2
    assert "pressure" in _one_line_error(capsys)


@pytest.mark.parametrize(
    ("argv", "expected"),
    [
        (["--camera", "helicopter"], "unknown camera 'helicopter'"),
        (["--quality", "ultra"], "unknown quality preset"),
        (["--size", "big"], "--size"),
        (["--what", "contour,hologram"], "unknown product"),
        (["--snapshots", "every:0"], "--snapshots"),
        (["--model", "/nonexistent/model"], "prepared model folder does not exist"),
        (["--what", "drape", "--map", "/nonexistent/depth.tif"], "hazard map"),
    ],
)
def test_bad_options(town_run, monkeypatch, capsys, argv, expected):
    assert run_cli([str(town_run), *argv], monkeypatch) == 2
    assert expected in _one_line_error(capsys)
    assert not (town_run / "render").exists()


def test_missing_bpy_names_the_install_command(town_run, tmp_path, monkeypatch, capsys):
    argv = [str(town_run), "--what", "photoreal", "--blender-python", str(tmp_path / "python")]
    assert run_cli(argv, monkeypatch) == 2
    message = _one_line_error(capsys)
    assert "bpy" in message and "tsunamisph render --install-blender" in message


def test_missing_bpy_is_a_note_when_photoreal_was_not_asked_for(town_run, monkeypatch, capsys):
    from tsunamisph.render.plan import make_plan
    from tsunamisph.render.quality import PRESETS

    monkeypatch.setattr("tsunamisph.render.blender_env.find_blender_python", lambda _=None: None)
    made = make_plan(town_run, quality=PRESETS["preview"])
    assert "photoreal" not in made.products
    assert any("--install-blender" in note for note in made.notes)


def test_bad_camera_file(town_run, tmp_path, monkeypatch, capsys):
    cams = tmp_path / "cams.toml"
    cams.write_text('[[camera]]\nname = "roof"\nview = "custom"\nposition = [0, 0, 10]\n')
    assert (
        run_cli([str(town_run), "--camera-file", str(cams), "--camera", "roof"], monkeypatch) == 2
    )
    assert "focal_point" in _one_line_error(capsys)


def test_model_folder_from_case_model_path(town_run, town_model, tmp_path):
    from tsunamisph.errors import InputError
    from tsunamisph.render.runfolder import open_run_folder
    from tsunamisph.render.scene import resolve_model_dir

    (town_run / "case.toml").write_text(f'spacing = 1.0\n[model]\npath = "{town_model}"\n')
    assert resolve_model_dir(open_run_folder(town_run), None) == town_model
    (town_run / "case.toml").write_text('spacing = 1.0\n[model]\npath = "../nowhere"\n')
    with pytest.raises(InputError, match="--model PREPARE_DIR"):
        resolve_model_dir(open_run_folder(town_run), None)
    assert resolve_model_dir(open_run_folder(town_run), town_model) == town_model
