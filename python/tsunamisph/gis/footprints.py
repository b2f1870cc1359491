"""From raw footprints to model buildings: reproject, repair, heights, clip, overlaps.

Order of the checks (all before any meshing or particle work):

1. reproject to the model CRS and shift by the model origin;
2. invalid (self-intersecting) outlines: repaired by ``shapely.make_valid`` (polygonal parts kept)
   with a warning counting them, or refused;
3. heights: the height attribute, else storeys x storey height, else the default height, each
   fallback counted in a warning; a building with none of them, or (unless ``bad_height =
   "fallback"``) with a zero/negative height, is refused;
4. clipped to the region (a warning counts the buildings cut by its edge), tiny ones dropped;
5. overlapping footprints merged (union, tallest height), reported, or refused.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import shapely
from pyproj import CRS, Transformer
from shapely.geometry import MultiPolygon, Polygon
from shapely.geometry.base import BaseGeometry

from tsunamisph.errors import InputError
from tsunamisph.gis.building_readers import Footprint
from tsunamisph.prepare.config import BuildingsConfig, HeightPolicy, InvalidPolicy, OverlapPolicy


@dataclass
class Building:
    """A building in model coordinates; ``ground``/``base``/``top`` are set from the terrain."""

    name: str
    source_id: str
    footprint: Polygon | MultiPolygon
    height: float
    height_from: str
    body: int = 0
    ground: float = 0.0
    base: float = 0.0
    top: float = 0.0
    merged_from: list[str] = field(default_factory=list)

    def parts(self) -> list[Polygon]:
        return list(getattr(self.footprint, "geoms", [self.footprint]))


def _polygonal(g: BaseGeometry) -> Polygon | MultiPolygon | None:
    parts = [p for p in getattr(g, "geoms", [g]) if p.geom_type in ("Polygon", "MultiPolygon")]
    polys = [q for p in parts for q in getattr(p, "geoms", [p]) if not q.is_empty]
    if not polys:
        return None
    return polys[0] if len(polys) == 1 else MultiPolygon(polys)


def _to_model(fps: list[Footprint], src: CRS, dst: CRS, origin: tuple[float, float]):
    t = None if src.equals(dst) else Transformer.from_crs(src, dst, always_xy=True)
    ox, oy = origin

    def f(xy: np.ndarray) -> np.ndarray:
        x, y = (xy[:, 0], xy[:, 1]) if t is None else t.transform(xy[:, 0], xy[:, 1])
        return np.column_stack([np.asarray(x) - ox, np.asarray(y) - oy])

    geoms = shapely.transform(np.array([fp.geom for fp in fps], dtype=object), f)
    return list(geoms)


def _height(fp: Footprint, cfg: BuildingsConfig, counts: dict[str, int]) -> tuple[float, str]:
    h = fp.height
    if h is not None and h <= 0:
        if cfg.bad_height == HeightPolicy.error:
            raise InputError(
                f"building {fp.id!r} has height {h:g} m (must be > 0)",
                file=fp.source,
                field=f"buildings.{cfg.height_attribute}",
                fix='correct the data or set buildings.bad_height = "fallback"',
            )
        counts["bad"] += 1
        h = None
    if h is not None:
        return h, "attribute"
    if fp.storeys is not None and fp.storeys > 0:
        counts["storeys"] += 1
        return fp.storeys * cfg.storey_height, "storeys"
    if cfg.default_height is not None:
        counts["default"] += 1
        return cfg.default_height, "default"
    raise InputError(
        f"building {fp.id!r} has no height ({cfg.height_attribute!r}) and no storeys",
        file=fp.source,
        field="buildings.default_height",
        fix="set buildings.default_height (m) or buildings.height_attribute",
    )


def _clean(g: BaseGeometry) -> Polygon | MultiPolygon | None:
    """Snap to 1 mm and drop collinear/duplicate vertices, so extrusions have no slivers."""
    g = shapely.set_precision(g, 1e-3)
    g = shapely.simplify(g, 1e-4, preserve_topology=True)
    return _polygonal(g) if not g.is_empty else None


def _merge_overlaps(blds: list[Building], cfg: BuildingsConfig, warnings: list[str]):
    geoms = np.array([b.footprint for b in blds], dtype=object)
    tree = shapely.STRtree(geoms)
    left, right = tree.query(geoms, predicate="intersects")
    keep = left < right
    left, right = left[keep], right[keep]
    if left.size:
        inter = shapely.area(shapely.intersection(geoms[left], geoms[right]))
        sig = inter > 1e-2
        left, right = left[sig], right[sig]
    if not left.size:
        return blds
    pairs = [f"{blds[a].source_id} & {blds[b].source_id}" for a, b in zip(left, right, strict=True)]
    shown = ", ".join(pairs[:5]) + (" ..." if len(pairs) > 5 else "")
    if cfg.overlaps == OverlapPolicy.error:
        raise InputError(
            f"{len(pairs)} pairs of building footprints overlap: {shown}",
            field="buildings.overlaps",
            fix='fix the data or set overlaps = "merge"',
        )
    if cfg.overlaps == OverlapPolicy.report:
        warnings.append(
            f"{len(pairs)} pairs of building footprints overlap (kept; the first "
            f"building owns the shared particles): {shown}"
        )
        return blds
    parent = list(range(len(blds)))

    def find(a: int) -> int:
        while parent[a] != a:
            parent[a] = parent[parent[a]]
            a = parent[a]
        return a

    for a, b in zip(left, right, strict=True):
        ra, rb = find(int(a)), find(int(b))
        if ra != rb:
            parent[max(ra, rb)] = min(ra, rb)
    groups: dict[int, list[int]] = {}
    for k in range(len(blds)):
        groups.setdefault(find(k), []).append(k)
    out = []
    for members in groups.values():
        if len(members) == 1:
            out.append(blds[members[0]])
            continue
        union = _clean(shapely.union_all([blds[k].footprint for k in members]))
        tallest = max(members, key=lambda k: blds[k].height)
        first = blds[members[0]]
        out.append(
            Building(
                first.name,
                first.source_id,
                union,
                blds[tallest].height,
                blds[tallest].height_from,
                merged_from=[blds[k].source_id for k in members],
            )
        )
    merged = sum(len(m) for m in groups.values() if len(m) > 1)
    warnings.append(
        f"{merged} overlapping buildings merged into "
        f"{sum(1 for m in groups.values() if len(m) > 1)} ({shown})"
    )
    return out


def make_buildings(
    files: list[tuple[list[Footprint], CRS]],
    cfg: BuildingsConfig,
    model_crs: CRS,
    origin: tuple[float, float],
    region: Polygon,
    warnings: list[str],
) -> list[Building]:
    """Model buildings (body ids 1..n) from raw footprints; ``region`` in model coordinates."""
    counts = {"storeys": 0, "default": 0, "bad": 0, "repaired": 0, "clipped": 0, "small": 0}
    blds: list[Building] = []
    for fps, crs in files:
        if not fps:
            continue
        for fp, geom in zip(fps, _to_model(fps, crs, model_crs, origin), strict=True):
            if not geom.is_valid:
                if cfg.invalid == InvalidPolicy.error:
                    raise InputError(
                        f"building {fp.id!r} has an invalid footprint "
                        f"({shapely.is_valid_reason(geom)})",
                        file=fp.source,
                        fix='fix the outline or set buildings.invalid = "repair"',
                    )
                geom = _polygonal(shapely.make_valid(geom))
                counts["repaired"] += 1
                if geom is None:
                    continue
            inside = geom.intersection(region)
            if inside.is_empty:
                continue
            height, source = _height(fp, cfg, counts)
            if inside.area < geom.area * (1 - 1e-9):
                counts["clipped"] += 1
            g = _clean(inside)
            if g is None or g.area < max(cfg.min_area, 1e-6):
                counts["small"] += 1
                continue
            blds.append(Building("", fp.id, g, float(height), source))
    n_total = len(blds)
    msgs = {
        "repaired": "invalid (self-intersecting) footprints repaired with shapely make_valid",
        "storeys": f"buildings without {cfg.height_attribute!r}: height = storeys x "
        f"{cfg.storey_height:g} m",
        "default": f"buildings without height or storeys: default_height = {cfg.default_height} m",
        "bad": "buildings with a zero/negative height replaced by the storeys/default height",
        "clipped": "buildings cut by the region's edge (only the part inside is modelled)",
        "small": f"footprints smaller than min_area = {cfg.min_area:g} m^2 dropped",
    }
    for key, text in msgs.items():
        if counts[key]:
            warnings.append(f"{counts[key]} {text}")
    blds = _merge_overlaps(blds, cfg, warnings) if len(blds) > 1 else blds
    for k, b in enumerate(blds, start=1):
        b.body = k
        b.name = f"bldg-{k:06d}"
    if n_total == 0:
        warnings.append("no building footprint lies inside the region")
    return blds
