"""What the beam tracer's caustic polygons give the solution: each element's exact area average
of its caustic irradiance, the caustic flux, and OUT/caustics.vtp.

An element's caustic irradiance is (1 / A_e) * integral over (element ∩ caustic polygon) of the
beam's irradiance E(x) (`radiosity.transport.beams.Beam.irradiance`: I cos / d^2 of the image
source times the chain's weights). The intersection is exact (shapely); it is cut into
triangles (a constrained Delaunay triangulation) and each triangle into 4^L similar ones until
its diameter is at most ``QUADRATURE_SPAN`` times its distance from the image source, each
integrated by the 7-point degree-5 rule of Dunavant (1985). Against a 16-times finer
integration the element averages agree to 1e-5 (tests/test_beams.py); a parallel beam (the
sun) is integrated exactly.
"""

from __future__ import annotations

import numpy as np
import shapely

from radiosity.scene.geometry import to_plane
from radiosity.transport.beams import BeamTrace, Caustic, DirectionalSource

#: a quadrature triangle spans at most this fraction of its distance from the image source
QUADRATURE_SPAN = 0.25
#: at most this many 4-way splits of one triangle
MAX_SPLITS = 6
#: Dunavant's degree-5 rule: barycentric points (7, 3) and weights (7,) summing to 1
_A1, _B1, _A2, _B2 = 0.059715871789770, 0.470142064105115, 0.797426985353087, 0.101286507323456
RULE_POINTS = np.array([[1 / 3, 1 / 3, 1 / 3],
                        [_A1, _B1, _B1], [_B1, _A1, _B1], [_B1, _B1, _A1],
                        [_A2, _B2, _B2], [_B2, _A2, _B2], [_B2, _B2, _A2]])
RULE_WEIGHTS = np.array([0.225] + [0.132394152788506] * 3 + [0.125939180544827] * 3)


def triangles_of(geom) -> np.ndarray:
    """(t, 3, 2) float64 triangles covering a shapely polygonal geometry (holes respected)."""
    if geom is None or geom.is_empty:
        return np.zeros((0, 3, 2))
    return triangles_of_many(np.array([geom], dtype=object))[0]


def triangles_of_many(geoms: np.ndarray):
    """Triangles covering each of an array (k,) of shapely polygonal geometries: ((t, 3, 2)
    float64, (t,) int64 the geometry each belongs to)."""
    cdt = shapely.constrained_delaunay_triangles(geoms)
    tris, owner = shapely.get_parts(cdt, return_index=True)
    keep = shapely.area(tris) > 0
    tris, owner = tris[keep], owner[keep]
    if len(tris) == 0:
        return np.zeros((0, 3, 2)), np.zeros(0, dtype=np.int64)
    coords = shapely.get_coordinates(shapely.get_exterior_ring(tris)).reshape(len(tris), 4, 2)
    return coords[:, :3], owner.astype(np.int64)


def integrate(caustic: Caustic, tris: np.ndarray) -> np.ndarray:
    """(t,) lm (white): the integral of the caustic's beam irradiance over each triangle
    (t, 3, 2) of the receiver's plane (in its frame)."""
    out = np.zeros(len(tris))
    if len(tris) == 0:
        return out
    poly, beam = caustic.receiver, caustic.beam
    o, u, v = poly.frame
    tri3 = o + tris[..., :1] * u + tris[..., 1:2] * v                       # (t, 3, 3)
    if isinstance(beam.source, DirectionalSource):
        level = np.zeros(len(tris), dtype=np.int64)
    else:
        diam = np.max(np.linalg.norm(tri3 - np.roll(tri3, 1, axis=1), axis=2), axis=1)
        dist = np.linalg.norm(tri3.mean(axis=1) - np.asarray(beam.source.position), axis=1)
        ratio = diam / np.maximum(QUADRATURE_SPAN * dist, 1e-300)
        level = np.clip(np.ceil(np.log2(np.maximum(ratio, 1.0))), 0, MAX_SPLITS).astype(np.int64)
    for L in np.unique(level):
        sel = np.nonzero(level == L)[0]
        sub, owner = _split(tri3[sel], int(L))
        pts = np.einsum("qk,tkj->tqj", RULE_POINTS, sub).reshape(-1, 3)
        area = 0.5 * np.linalg.norm(np.cross(sub[:, 1] - sub[:, 0], sub[:, 2] - sub[:, 0]), axis=1)
        e = beam.irradiance(pts, np.tile(poly.normal, (len(pts), 1))).reshape(len(sub), -1)
        np.add.at(out, sel[owner], area * (e @ RULE_WEIGHTS))
    return out


def _split(tris: np.ndarray, times: int):
    """Each triangle (t, 3, 3) cut ``times`` times into 4 similar ones: (t 4^times, 3, 3) and
    the original triangle of each."""
    owner = np.arange(len(tris))
    for _ in range(times):
        a, b, c = tris[:, 0], tris[:, 1], tris[:, 2]
        ab, bc, ca = 0.5 * (a + b), 0.5 * (b + c), 0.5 * (c + a)
        tris = np.concatenate([np.stack(t, axis=1) for t in
                               ((a, ab, ca), (ab, b, bc), (ca, bc, c), (ab, bc, ca))])
        owner = np.tile(owner, 4)
    return tris, owner


def element_caustic(mesh, trace: BeamTrace, hidden) -> np.ndarray:
    """(n_sources, ne) float64 lux (white: before each source's scale), each element's exact
    area average of the caustic irradiance on it; zero on hidden elements and panes.

    mesh : radiosity.mesh.build.Mesh (its ``patch_polygon`` numbers are the trace's polygons')
    hidden : (ne,) bool
    """
    out = np.zeros((trace.n_sources, mesh.n_elements))
    if not trace.caustics:
        return out
    elem_poly = mesh.patch_polygon[mesh.elem_patch]
    for index in sorted({c.receiver.index for c in trace.caustics}):
        elems = np.nonzero((elem_poly == index) & ~np.asarray(hidden))[0]
        if len(elems) == 0:
            continue
        caustics = trace.caustics_on(index)
        outlines = _element_outlines(mesh, elems, caustics[0].receiver.frame)
        tree = shapely.STRtree(outlines)
        for c in caustics:
            hit = tree.query(c.region, predicate="intersects")
            if len(hit) == 0:
                continue
            shapely.prepare(c.region)
            inside = shapely.contains_properly(c.region, outlines[hit])  # no cut needed
            parts = outlines[hit].copy()
            parts[~inside] = shapely.intersection(parts[~inside], c.region)
            tris, owner = triangles_of_many(parts)
            e = elems[hit[owner]]
            np.add.at(out[c.beam.light], e, integrate(c, tris) / mesh.elem_area[e])
    return out


def _element_outlines(mesh, elems, frame) -> np.ndarray:
    """(k,) shapely Polygons of the elements in a receiver's plane frame."""
    corners = mesh.elem_corners[elems]
    out = np.empty(len(elems), dtype=object)
    for quad in (True, False):
        sel = np.nonzero((corners[:, 3] >= 0) == quad)[0]
        if len(sel):
            c = corners[sel] if quad else corners[sel, :3]
            xy = to_plane(mesh.vertices[c], frame)
            out[sel] = shapely.polygons(xy)
    return out


def caustic_flux(trace: BeamTrace) -> np.ndarray:
    """(n_caustics,) lm (white): the flux each caustic polygon receives."""
    return np.array([integrate(c, triangles_of(c.region)).sum() for c in trace.caustics])


def write_caustics_vtp(path, trace: BeamTrace, scales, run_id: str | None = None) -> None:
    """OUT/caustics.vtp: the caustic polygons (a polygon with holes as its triangles), cell
    arrays ``irradiance`` (lux at the cell's centroid, the source's scale included, luminous),
    ``source`` (the source's index; field data ``source_names``), ``polygon`` (the scene
    polygon it lies on). scales : (n_sources,) luminous scale (dimming x colour, Y) per source."""
    import pyvista as pv

    points, faces, irr, src, poly = [], [], [], [], []
    n = 0
    for c in trace.caustics:
        o, u, v = c.receiver.frame
        for part in shapely.get_parts(c.region):
            rings = [np.asarray(part.exterior.coords)[:-1]] if not part.interiors else list(triangles_of(part))
            for ring in rings:
                xyz = o + ring[:, :1] * u + ring[:, 1:2] * v
                points.append(xyz)
                faces.append(np.concatenate([[len(xyz)], n + np.arange(len(xyz))]))
                n += len(xyz)
                centre = to_plane(xyz, c.receiver.frame).mean(axis=0)
                cen = (o + centre[0] * u + centre[1] * v)[None]
                e = c.beam.irradiance(cen, c.receiver.normal[None])[0]
                irr.append(e * float(scales[c.beam.light]))
                src.append(c.beam.light)
                poly.append(c.receiver.index)
    mesh = pv.PolyData(np.concatenate(points) if points else np.zeros((0, 3)),
                       faces=np.concatenate(faces).astype(np.int64) if faces else None)
    mesh.cell_data["irradiance"] = np.asarray(irr, dtype=np.float64)
    mesh.cell_data["source"] = np.asarray(src, dtype=np.int64)
    mesh.cell_data["polygon"] = np.asarray(poly, dtype=np.int64)
    mesh.field_data["source_names"] = np.asarray(trace.names or [""], dtype=str)
    if run_id is not None:
        mesh.field_data["run_id"] = np.asarray([run_id])
    mesh.save(str(path), binary=True)
