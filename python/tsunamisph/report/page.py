"""``write_report(DIR)``: the run folder's report as one self-contained HTML file.

Everything is inside the file: pictures and the glTF scene as base64, the style sheet and the
scripts inline (three.js from ``vendor/``), so it opens offline and can be forwarded as it is.
A part the run folder lacks (no post, no render, no probes) is stated in its section.
"""

from __future__ import annotations

import datetime
import shlex
from importlib import metadata
from pathlib import Path
from typing import Any

from jinja2 import Environment, FileSystemLoader, StrictUndefined

from tsunamisph.render.atomic import atomic_path
from tsunamisph.report.facts import run_facts, size, warnings
from tsunamisph.report.images import data_uri, draped_maps, hazard_maps, render_pictures
from tsunamisph.report.plots import probe_plots
from tsunamisph.report.runfolder import RunFolder, open_run
from tsunamisph.report.scene import MAX_SCENE_BYTES, last_scene, viewer
from tsunamisph.report.tables import buildings_table, sites_table

HERE = Path(__file__).resolve().parent
DEFAULT_NAME = "report.html"


def _version() -> str:
    try:
        return metadata.version("tsunamisph")
    except metadata.PackageNotFoundError:
        from tsunamisph import __version__

        return __version__


def _missing(run: RunFolder) -> dict[str, str]:
    """Per section, the sentence that stands in for a part the run folder lacks."""
    d = shlex.quote(str(run.root))
    out: dict[str, str] = {}
    if run.post is None:
        if "model" not in run.case:
            text = (
                "The case has no [model]: hazard maps, building loads and evacuation sites are "
                "made on a prepared model's land grid (docs/case-reference-model.md)."
            )
        else:
            text = f"The post stage has not been run on this folder: tsunamisph post {d}"
        out["maps"] = out["buildings"] = out["sites"] = text
    if "model" in run.case and run.model_dir is None:
        out["model"] = (
            "The prepared model that case.toml names ([model] path) was not found: "
            f"{run.case['model'].get('path')}"
        )
    render_hint = f"tsunamisph render {d} --what contour,scene,drape --snapshots last"
    if run.render is None:
        out["pictures"] = f"The render stage has not been run on this folder: {render_hint}"
        out["scene"] = out["pictures"]
    return out


def _scene_context(run: RunFolder, missing: dict[str, str]) -> tuple[dict | None, Any]:
    """The embedded scene and the viewer bundle, or (None, None) with the reason in missing."""
    if "scene" in missing:
        return None, None
    scene = last_scene(run.root, run.render)
    if scene is None:
        missing["scene"] = (
            "render/scene/ holds no glTF scene: tsunamisph render "
            f"{shlex.quote(str(run.root))} --what scene --snapshots last"
        )
        return None, None
    if scene.base64 is None:
        missing["scene"] = (
            f"The scene {scene.source} ({size(scene.size)}) is larger than "
            f"{size(MAX_SCENE_BYTES)} and is not embedded; open it in a glTF viewer."
        )
        return None, None
    bundle = viewer()
    if bundle is None:
        missing["scene"] = (
            "This installation of tsunamisph was built without its three.js bundle "
            f"(scripts/vendor-js.sh before building), so the page cannot show {scene.source}."
        )
        return None, None
    return {"source": scene.source, "size": size(scene.size), "data": scene.base64}, bundle


def build_context(run: RunFolder) -> dict[str, Any]:
    missing = _missing(run)
    post, render = run.post, run.render
    scene, bundle = _scene_context(run, missing)
    buildings = buildings_table(post) if post else None
    sites = sites_table(post) if post else None
    if post is not None and (sites is None or not sites.rows):
        missing["sites"] = "The case has no evacuation sites ([[evacuation_site]], docs/post.md)."
        sites = None
    if post is not None and (buildings is None or not buildings.rows):
        missing["buildings"] = "The model has no buildings."
        buildings = None
    plots = probe_plots(run)
    if not plots:
        missing["probes"] = "The case has no probes ([[probe]], docs/case-reference.md)."
    pictures = render_pictures(run.root, render) if render else []
    if render is not None and not pictures:
        missing["pictures"] = "render/ holds no contour pictures or photorealistic frames."
    return {
        "title": str(run.summary.get("case") or run.root.name),
        "run_dir": str(run.root.resolve()),
        "version": _version(),
        "written": datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M UTC"),
        "facts": run_facts(run),
        "warnings": warnings(run),
        "maps": hazard_maps(run.root, post) if post else [],
        "draped": draped_maps(run.root, render) if render else [],
        "buildings": buildings,
        "sites": sites,
        "plots": [{"title": p.title, "uri": data_uri(p.png, "image/png")} for p in plots],
        "pictures": pictures,
        "scene": scene,
        "viewer": bundle,
        "missing": missing,
        "css": (HERE / "static" / "report.css").read_text(encoding="utf-8"),
        "script": (HERE / "static" / "report.js").read_text(encoding="utf-8"),
        "viewer_script": (HERE / "static" / "viewer.js").read_text(encoding="utf-8"),
    }


def render_html(context: dict[str, Any]) -> str:
    env = Environment(
        loader=FileSystemLoader(HERE / "templates"),
        autoescape=True,
        undefined=StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
    )
    return env.get_template("report.html.j2").render(**context)


def write_report(run_dir: str | Path, out: str | Path | None = None) -> Path:
    """Write the report of the run folder ``run_dir`` to ``out`` (default DIR/report.html)."""
    run = open_run(run_dir)
    path = Path(out) if out is not None else run.root / DEFAULT_NAME
    html = render_html(build_context(run))
    with atomic_path(path) as tmp:
        tmp.write_text(html, encoding="utf-8")
    return path
