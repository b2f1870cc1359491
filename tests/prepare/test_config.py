"""The configuration types: documented units, generated reference in sync, strict parsing."""

from __future__ import annotations

from prepare_helpers import REPO

from tsunamisph.prepare.config import load_config
from tsunamisph.prepare.schema import TABLES, is_table, render


def test_config_reference_is_generated_from_the_types():
    assert (REPO / "docs" / "prepare-config.md").read_text() == render(), (
        "regenerate: python -m tsunamisph.prepare.schema > docs/prepare-config.md"
    )


def test_every_quantity_states_its_unit():
    for _, model in TABLES:
        for name, field in model.model_fields.items():
            if is_table(field.annotation):
                continue
            assert field.description, f"{model.__name__}.{name} has no description"
            if field.annotation in (float, float | None):
                assert "(" in field.description, f"{model.__name__}.{name}: no unit"


def test_shipped_cases_parse():
    for case in ("prepare_merewether.toml", "prepare_yokosuka.toml"):
        cfg = load_config(REPO / "cases" / case)
        assert cfg.spacing == 1.0
    demo = REPO / "python" / "tsunamisph" / "data" / "demo_merewether" / "prepare.toml"
    assert load_config(demo).water.bodies[0].kind.value == "block"


def test_bundled_demo_input_prepares(tmp_path, load):
    from tsunamisph.prepare.pipeline import prepare

    demo = REPO / "python" / "tsunamisph" / "data" / "demo_merewether"
    assert sum(f.stat().st_size for f in demo.iterdir()) < 1_000_000
    report = prepare(demo / "prepare.toml", tmp_path / "out")
    doc, b, fl = load(tmp_path / "out")
    assert len(doc["bodies"]) - 1 == 21  # 24 houses, three touching pairs merged
    assert len(fl) > 5000 and report["particles"]["duplicate_sites"] == 0
    assert (fl.velocity[:, 0] < -6).all()
