"""The report's plan of a grid: the false-colour illuminance map with labelled isolines (lux),
under the room's outline, the furniture footprints and the luminaire positions (PNG bytes)."""

from __future__ import annotations

import io

import numpy as np

#: the plan's colour map (the HTML test compares the page's pixels with it)
CMAP = "viridis"
#: filled bands of the map (its levels are FILL_LEVELS + 1 values from E_min to E_max)
FILL_LEVELS = 23
#: isoline levels per plan
ISOLINES = 6
#: dots per inch of the plan PNG
DPI = 100


def plan_axes(scene, grid, points: np.ndarray):
    """Two unit axes (e1, e2) (3,) of the plan: a work plane's horizontal axes (as
    radiosity.transport.sensors.lattice_for lays them), or a rectangle grid's u and v."""
    if grid is not None and grid.height is None and grid.u is not None:
        u, v = np.asarray(grid.u, float), np.asarray(grid.v, float)
        return u / np.linalg.norm(u), v / np.linalg.norm(v)
    up = np.asarray(scene.up if scene is not None else [0, 0, 1], float)
    up = up / np.linalg.norm(up)
    e1 = np.array([1.0, 0, 0]) if abs(up[0]) < 0.9 else np.array([0, 1.0, 0])
    e1 = e1 - (e1 @ up) * up
    e1 /= np.linalg.norm(e1)
    return e1, np.cross(up, e1)


def plan_png(scene, grid, points: np.ndarray, illuminance: np.ndarray, *, title: str = "") -> bytes:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    e1, e2 = plan_axes(scene, grid, points)
    xy = np.stack([points @ e1, points @ e2], axis=1) if len(points) else np.zeros((0, 2))
    fig, ax = plt.subplots(figsize=(6.4, 5.0), dpi=DPI)
    horizontal = grid is None or grid.height is not None
    if len(xy) >= 3 and np.ptp(illuminance) > 0 and np.linalg.matrix_rank(xy - xy.mean(axis=0)) == 2:
        levels = np.linspace(illuminance.min(), illuminance.max(), FILL_LEVELS + 1)
        cf = ax.tricontourf(xy[:, 0], xy[:, 1], illuminance, levels=levels, cmap=CMAP)
        lines = ax.tricontour(xy[:, 0], xy[:, 1], illuminance,
                              levels=np.linspace(illuminance.min(), illuminance.max(), ISOLINES + 2)[1:-1],
                              colors="white", linewidths=0.8)
        ax.clabel(lines, fmt="%.0f lx", fontsize=7)
        fig.colorbar(cf, ax=ax, label="Illuminance (lx)", shrink=0.85)
    elif len(xy):
        sc = ax.scatter(xy[:, 0], xy[:, 1], c=illuminance, cmap=CMAP, s=30)
        fig.colorbar(sc, ax=ax, label="Illuminance (lx)", shrink=0.85)
    if scene is not None and horizontal:
        _draw_room(ax, scene, e1, e2)
    ax.set_aspect("equal")
    ax.set_xlabel("m")
    ax.set_ylabel("m")
    ax.set_title(title)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=DPI)
    plt.close(fig)
    return buf.getvalue()


def _draw_room(ax, scene, e1, e2):
    """Outline of the floor (the lowest upward-facing polygons), footprints of what stands in
    the room (polygons between floor and ceiling, projected and merged), luminaires."""
    import shapely

    from radiosity.scene.geometry import polygon_normal_area

    up = np.cross(e1, e2)
    polys = [(np.asarray(p, float), polygon_normal_area(np.asarray(p, float))) for s in scene.surfaces for p in s.polygons]
    if not polys:
        return
    heights = np.array([p[:, :] @ up for p, _ in polys], dtype=object)
    lows = [float(h.min()) for h in heights]
    highs = [float(h.max()) for h in heights]
    floor_z, top_z = min(lows), max(highs)
    span = max(top_z - floor_z, 1e-9)
    eps = 0.01 * span

    def flat(p):
        return shapely.Polygon(np.stack([p @ e1, p @ e2], axis=1)).buffer(0)

    floor = [flat(p) for (p, (n, a)), lo, hi in zip(polys, lows, highs)
             if n @ up > 0.99 and hi < floor_z + eps and a > 0]
    items = [flat(p) for (p, (n, a)), lo, hi in zip(polys, lows, highs)
             if lo > floor_z + eps * 0.5 and hi < top_z - eps and abs(n @ up) > 0.1 and a > 0]
    for geom, style in ((shapely.union_all(floor) if floor else None, dict(color="black", linewidth=1.6)),
                        (shapely.union_all(items) if items else None, dict(color="white", linewidth=1.0, linestyle="--"))):
        if geom is None or geom.is_empty:
            continue
        for part in getattr(geom, "geoms", [geom]):
            if part.geom_type != "Polygon":
                continue
            x, y = part.exterior.xy
            ax.plot(x, y, **style)
    for lum in scene.luminaires:
        p = np.asarray(lum.position, float)
        ax.plot(p @ e1, p @ e2, marker="*", color="red", markersize=11, markeredgecolor="white")
        ax.annotate(lum.name, (p @ e1, p @ e2), textcoords="offset points", xytext=(5, 5), fontsize=7, color="white")
