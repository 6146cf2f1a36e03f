"""Beam tracing of caustic polygons (Heckbert and Hanrahan 1984; Watt 1990): the light of a
point source (or of a directional source, the sun) by way of planar mirrors and panes.

A *beam* is the pencil of rays from a (virtual) source through a lit region of a specular
polygon (its *window*). From each source a beam leaves through every mirror and pane polygon
it sees; the window is the polygon less the shadows that the polygons between the source and
it cast on it (projected onto the window's plane from the source; shapely does the polygon
work). Every polygon beyond the window is projected onto the window's plane the same way; where
projections overlap the nearer polygon wins (tested on a point of each overlap), so each
polygon gets the exact part of the window through which the beam reaches it. That part,
carried back onto the polygon's own plane, is a *caustic polygon* on a diffuse surface (and on
a mirror's diffuse part), and a new window where the polygon is a mirror (the source mirrored
in its plane: Wallace et al.'s virtual source) or a pane (a transmitted beam with the same
source and a reflected one with the mirrored source), recursively up to ``specular_depth``
specular bounces and down to ``specular_threshold`` of the chain's weight.

Inside a caustic polygon the irradiance is that of the image source, I(direction) cos / d^2
(`raytrace.emitters.PointEmitter.mirrored`, evaluated by its own `illuminate_white`), times the
chain's weights: a mirror's specular reflectance, a pane's Fresnel slab transmittance T(theta)
or reflectance R(theta) (`raytrace.optics.fresnel.slab`) at the angle the ray meets it. No
shadow ray is needed: the occluders were clipped out of the beam. Panes are thin (no lateral
shift), as the extended form factors and the shadow rays through panes treat them.

The source side is one of two kinds, handled by the same code: a `PointEmitter` (central
projection from its position) or a `DirectionalSource` (the sun: parallel projection along its
direction, irradiance E_n cos). Lengths in metres, irradiance in lux (luminous, before a
source's colour).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np
import shapely

from radiosity.scene import tolerances
from radiosity.scene.geometry import clip_polygon, plane_frame, polygon_normal_area, to_plane
from radiosity.scene.materials import DIFFUSE, MIRROR, PANE
from raytrace.optics import fresnel

#: the kind of a polygon that blocks beams but neither passes nor receives them
ABSORB = -1

#: specular events of a chain: a mirror's reflection, a pane passed, a pane's reflection
EV_MIRROR, EV_TRANSMIT, EV_REFLECT = 0, 1, 2


@dataclass(frozen=True)
class DirectionalSource:
    """A source at infinity (the sun): parallel light travelling along ``direction`` (3,) unit,
    ``normal_illuminance`` lux on a plane facing it, ``color`` (3,) per channel; ``name`` for
    the outputs. It answers what the beam tracer asks of a `raytrace.emitters.PointEmitter`:
    `mirrored` (the direction reflected) and `illuminate_white`."""

    direction: np.ndarray
    normal_illuminance: float
    color: np.ndarray = field(default_factory=lambda: np.ones(3))
    name: str = "sun"

    def __post_init__(self):
        d = np.asarray(self.direction, dtype=np.float64)
        object.__setattr__(self, "direction", d / np.linalg.norm(d))
        object.__setattr__(self, "color", np.asarray(self.color, dtype=np.float64))

    @property
    def scale(self) -> np.ndarray:
        """(3,) the multiplier of its white caustic light (as a luminaire's `Source.scale`)."""
        return self.color

    def mirrored(self, plane_point, plane_normal) -> "DirectionalSource":
        """The source seen in a plane mirror: its direction reflected (plane_point unused)."""
        n = np.asarray(plane_normal, dtype=np.float64)
        return replace(self, direction=self.direction - 2.0 * (self.direction @ n) * n)

    def illuminate_white(self, points, normals, offset: float):
        """`raytrace.emitters.ShadowRays` toward the source (tmax infinite): E = E_n cos, (m, 1) lux."""
        from raytrace.emitters import ShadowRays

        p = np.asarray(points, dtype=np.float64)
        n = np.asarray(normals, dtype=np.float64)
        dirs = np.tile(-self.direction, (len(p), 1))
        cos = n @ -self.direction
        return ShadowRays(p + offset * n, dirs, np.full(len(p), np.inf),
                          (self.normal_illuminance * np.clip(cos, 0.0, None))[:, None], cos > 0)


@dataclass(frozen=True)
class Polygon:
    """A planar scene polygon as the beam tracer sees it: ``index`` its number in
    `radiosity.mesh.build.scene_polygons` (the mesh's ``patch_polygon``), ``points`` (k, 3) m,
    unit ``normal``, its plane ``frame`` (`radiosity.scene.geometry.plane_frame`), ``outline``
    (shapely Polygon in that frame), ``kind`` (radiosity.scene.materials DIFFUSE, MIRROR,
    PANE) and the coefficients: ``specular`` (Y), ``ior``, ``transmittance`` (Y)."""

    index: int
    points: np.ndarray
    normal: np.ndarray
    frame: tuple
    outline: object
    kind: int
    specular: float
    ior: float
    transmittance: float


@dataclass(frozen=True)
class Beam:
    """Light of ``source`` (an image source after reflections) through ``region`` (a shapely
    geometry in the frame of the polygon ``window``). ``chain``: ((interaction, normal (3,)
    unfolded into the image's space, specular, ior, transmittance), ...), the specular events
    the light met on its way; ``light`` the index of the original source."""

    source: object
    window: Polygon
    region: object
    chain: tuple
    light: int

    @property
    def depth(self) -> int:
        return len(self.chain)

    def weight(self, directions: np.ndarray) -> np.ndarray:
        """(m,) the chain's weight for unit travel directions (m, 3) of the image's rays."""
        w = np.ones(len(directions))
        for kind, n, s, ior, tau in self.chain:
            if kind == EV_MIRROR:
                w = w * s
            else:
                R, T = fresnel.slab(np.abs(directions @ n), ior, tau)
                w = w * (T if kind == EV_TRANSMIT else R)
        return w

    def irradiance(self, points: np.ndarray, normals: np.ndarray) -> np.ndarray:
        """(m,) lux, white, at points (m, 3) facing unit ``normals`` inside the beam (the image
        source's I cos / d^2 or E_n cos, times the chain's weights)."""
        sr = self.source.illuminate_white(points, normals, 0.0)
        return sr.irradiance[:, 0] * self.weight(-sr.directions) * sr.valid


@dataclass(frozen=True)
class Caustic:
    """A caustic polygon: ``region`` (shapely, in the frame of the receiving polygon
    ``receiver``) lit by ``beam``."""

    receiver: Polygon
    region: object
    beam: Beam


@dataclass
class BeamTrace:
    """The result of `trace_beams`: every beam (``beams``), every caustic polygon
    (``caustics``), the polygons (``polygons``), the number of sources and their names."""

    polygons: list
    beams: list
    caustics: list
    n_sources: int
    names: list

    def caustics_on(self, index: int) -> list:
        return [c for c in self.caustics if c.receiver.index == index]


def scene_beam_polygons(scene, absorbing=frozenset()) -> list[Polygon]:
    """The scene's polygons as `Polygon` records, in `radiosity.mesh.build.scene_polygons`
    order, with each material's kind (the material rule of radiosity.scene.materials), or
    `ABSORB` on the surfaces ``absorbing`` names."""
    from radiosity.mesh.build import scene_polygons
    from radiosity.scene.materials import material_kinds

    kind, spec, ior, tau = material_kinds(scene.materials)
    out = []
    for i, (surface, poly, mid) in enumerate(scene_polygons(scene)):
        poly = np.asarray(poly, dtype=np.float64)
        n, _ = polygon_normal_area(poly)
        frame = plane_frame(poly, n)
        outline = shapely.make_valid(shapely.Polygon(to_plane(poly, frame)))
        out.append(Polygon(i, poly, n, frame, outline, ABSORB if surface in absorbing else int(kind[mid]), float(spec[mid]),
                           float(ior[mid]), float(tau[mid])))
    return out


def trace_beams(polygons: list[Polygon], sources: list, *, depth: int, threshold: float,
                names: list | None = None) -> BeamTrace:
    """Beams from each source (a `raytrace.emitters.PointEmitter` or a `DirectionalSource`)
    through the specular polygons among ``polygons`` (see `scene_beam_polygons`), recursively
    to ``depth`` specular bounces, chains whose weight (at the window's centre) falls below
    ``threshold`` dropped. The daylight's sun is traced by passing a `DirectionalSource`.
    Returns a `BeamTrace`."""
    beams, caustics = [], []
    names = list(names) if names is not None else [getattr(s, "name", f"source {i}") for i, s in enumerate(sources)]
    if depth < 1 or not polygons:
        return BeamTrace(polygons, beams, caustics, len(sources), names)
    scale = max(float(np.ptp(np.concatenate([p.points for p in polygons]), axis=0).max()), 1e-9)
    eps = tolerances.BEAM_PLANE_DISTANCE * scale
    k = max(len(p.points) for p in polygons)
    pad = np.stack([np.concatenate([p.points, np.repeat(p.points[-1:], k - len(p.points), axis=0)])
                    for p in polygons])  # (n, k, 3): every polygon's corners, the last repeated
    scene = (polygons, pad, eps)
    todo = []
    for li, src in enumerate(sources):
        for win in polygons:
            if win.kind in (DIFFUSE, ABSORB):
                continue
            side = _side(src, win)
            if side == 0 or (win.kind == MIRROR and side < 0):  # a mirror's back reflects nothing
                continue
            region = _seen_window(src, win, scene)
            if region is None:
                continue
            todo += _spawn(Beam(src, win, region, (), li), win, region, threshold)
    while todo:
        beam = todo.pop()
        beams.append(beam)
        for poly, lit, front in _propagate(beam, scene):
            if front and poly.kind not in (PANE, ABSORB):
                caustics.append(Caustic(poly, lit, beam))
            if beam.depth < depth and poly.kind not in (DIFFUSE, ABSORB) and (front or poly.kind == PANE):
                todo += _spawn(beam, poly, lit, threshold)
    return BeamTrace(polygons, beams, caustics, len(sources), names)


def caustic_at_points(trace: BeamTrace, points, normals, intersector, offset: float) -> np.ndarray:
    """(n_sources, m) lux (white) by way of the traced beams at points (m, 3) with unit normals
    (a sensor grid in the air or on a surface): a point is in a beam where the ray from the
    image source to it crosses the window's lit region and the segment from there to the point
    is clear (plain occlusion: a pane in the way is a beam of its own)."""
    points = np.asarray(points, dtype=np.float64)
    normals = np.asarray(normals, dtype=np.float64)
    out = np.zeros((trace.n_sources, len(points)))
    for beam in trace.beams:
        win = beam.window
        down = _downstream(beam.source, win, points + offset * normals)
        idx = np.nonzero(down)[0]
        if len(idx) == 0:
            continue
        x = points[idx] + offset * normals[idx]
        y = _project_points(beam.source, x, win.points[0], win.normal)
        uv = to_plane(y, win.frame)
        inside = shapely.contains_xy(beam.region, uv[:, 0], uv[:, 1])
        idx, x, y = idx[inside], x[inside], y[inside]
        if len(idx) == 0:
            continue
        e = beam.irradiance(points[idx], normals[idx])
        lit = e > 0
        idx, x, y, e = idx[lit], x[lit], y[lit], e[lit]
        if len(idx) == 0:
            continue
        leg = y - x
        dist = np.linalg.norm(leg, axis=1)
        clear = ~intersector.occluded(x, leg, np.maximum(dist - 2 * offset, 0.0))
        np.add.at(out[beam.light], idx, e * clear)
    return out


# --- the geometry of one beam --------------------------------------------------------------


def _side(src, poly: Polygon) -> int:
    """+1 where the light arrives on the front of ``poly``, -1 on its back, 0 in its plane."""
    if isinstance(src, DirectionalSource):
        c = -(src.direction @ poly.normal)
    else:
        c = (np.asarray(src.position) - poly.points[0]) @ poly.normal
    scale = tolerances.BEAM_PLANE_DISTANCE * max(1.0, float(np.abs(poly.points).max()))
    return 0 if abs(c) <= scale else int(np.sign(c))


def _downstream(src, poly: Polygon, x: np.ndarray) -> np.ndarray:
    """(m,) bool, points beyond ``poly``'s plane as seen from the source."""
    s = (x - poly.points[0]) @ poly.normal
    return s * _side(src, poly) < 0


def _project_points(src, x: np.ndarray, o: np.ndarray, n: np.ndarray) -> np.ndarray:
    """Points (m, 3) projected along the source's rays onto the plane (o, n)."""
    if isinstance(src, DirectionalSource):
        d = src.direction
        return x - (((x - o) @ n) / (d @ n))[:, None] * d
    p = np.asarray(src.position, dtype=np.float64)
    v = x - p
    t = ((o - p) @ n) / (v @ n)
    return p + t[:, None] * v


def _frustum(src, win: Polygon, region) -> list:
    """Half-spaces (point, inward normal) bounding the rays from the source through the box
    around ``region`` (2-D, in the window's frame)."""
    x0, y0, x1, y1 = region.bounds
    o, u, v = win.frame
    corners = np.array([o + a * u + b * v for a, b in ((x0, y0), (x1, y0), (x1, y1), (x0, y1))])
    centre = corners.mean(axis=0)
    planes = []
    for k in range(4):
        a, b = corners[k], corners[(k + 1) % 4]
        if isinstance(src, DirectionalSource):
            n = np.cross(b - a, src.direction)
        else:
            n = np.cross(b - a, a - np.asarray(src.position))
        if np.linalg.norm(n) == 0:
            continue
        n = n / np.linalg.norm(n)
        if (centre - a) @ n < 0:
            n = -n
        planes.append((a, n))
    return planes


def _clip(points: np.ndarray, planes: list, eps: float):
    """A planar polygon (k, 3) clipped to the half-spaces (Sutherland and Hodgman,
    `radiosity.scene.geometry.clip_polygon`); None if nothing is left."""
    poly = points
    for o, n in planes:
        if len(poly) < 3:
            return None
        s = (poly - o) @ n
        if np.all(s >= -eps):
            continue
        if np.all(s <= eps):
            return None
        poly = clip_polygon(poly, s)
    return poly if len(poly) >= 3 else None


def _shadow_of(src, poly: Polygon, planes: list, win: Polygon, eps: float):
    """The projection (shapely, window frame) of ``poly`` clipped to ``planes``, or None."""
    part = _clip(poly.points, planes, eps)
    if part is None:
        return None
    uv = to_plane(_project_points(src, part, win.points[0], win.normal), win.frame)
    g = shapely.make_valid(shapely.Polygon(uv))
    return g if g.area > 0 else None


def _seen_window(src, win: Polygon, scene):
    """The part of ``win`` the source lights directly: its outline less the projections of
    the polygons between the source and it; None if nothing. scene: (polygons, their padded
    corners (n, k, 3), eps m)."""
    _, _, eps = scene
    region = win.outline
    frustum = _frustum(src, win, region)
    side = _side(src, win)
    upstream = [(win.points[0], side * win.normal)] + frustum
    shadows = [s for p in _near(scene, upstream) if p.index != win.index
               and (s := _shadow_of(src, p, upstream, win, eps)) is not None]
    if shadows:
        region = region.difference(shapely.union_all(shadows))
    return _polygonal(region, tolerances.BEAM_SLIVER_AREA * win.outline.area)


def _propagate(beam: Beam, scene):
    """What the beam reaches first: yields (polygon, its lit part as shapely in the polygon's
    own frame, whether it is lit on its front)."""
    eps = scene[2]
    win, src = beam.window, beam.source
    side = _side(src, win)
    down = [(win.points[0], -side * win.normal)] + _frustum(src, win, beam.region)
    min_area = tolerances.BEAM_SLIVER_AREA * win.outline.area
    cands = []
    for p in _near(scene, down):
        if p.index == win.index:
            continue
        s = _shadow_of(src, p, down, win, eps)
        if s is None:
            continue
        s = _polygonal(s.intersection(beam.region), min_area)
        if s is not None:
            cands.append((p, s))
    if not cands:
        return
    tree = shapely.STRtree([s for _, s in cands])
    o, u, v = win.frame
    for i, (p, s) in enumerate(cands):
        front = []
        for j in tree.query(s):
            if j == i:
                continue
            q, t = cands[j]
            ov = _polygonal(s.intersection(t), min_area)
            if ov is None:
                continue
            y = ov.representative_point()
            Y = o + y.x * u + y.y * v
            if _distance(src, q, Y) < _distance(src, p, Y):
                front.append(t)
        lit = _polygonal(s.difference(shapely.union_all(front)) if front else s, min_area)
        if lit is None:
            continue
        # carried onto p's plane, make_valid may leave lines beside the area (a sliver folded
        # flat): only the polygonal part lands
        landed = _polygonal(_carry(src, lit, win, p), tolerances.BEAM_SLIVER_AREA * p.outline.area)
        if landed is not None:
            yield p, landed, _side(src, p) > 0


def _distance(src, poly: Polygon, Y: np.ndarray) -> float:
    """How far along the source's ray through Y (on the window) it meets ``poly``'s plane."""
    n = poly.normal
    if isinstance(src, DirectionalSource):
        return float(((poly.points[0] - Y) @ n) / (src.direction @ n))
    p = np.asarray(src.position, dtype=np.float64)
    return float(((poly.points[0] - p) @ n) / ((Y - p) @ n))


def _carry(src, region, win: Polygon, poly: Polygon):
    """``region`` (window frame) carried along the source's rays onto ``poly``'s plane, in its
    frame (a projective map: straight edges stay straight)."""
    o, u, v = win.frame

    def move(xy):
        Y = o + xy[:, :1] * u + xy[:, 1:2] * v
        X = _project_points(src, Y, poly.points[0], poly.normal)
        return to_plane(X, poly.frame)

    return shapely.make_valid(shapely.transform(region, move))


def _spawn(beam: Beam, poly: Polygon, lit, threshold: float) -> list:
    """The beams leaving ``poly`` (a mirror or pane) lit on ``lit`` (its frame) by ``beam``."""
    src, n = beam.source, poly.normal
    house = np.eye(3) - 2.0 * np.outer(n, n)
    mirrored = tuple((k, house @ m, s, i, t) for k, m, s, i, t in beam.chain)
    image = src.mirrored(poly.points[0], n)
    if poly.kind == MIRROR:
        events = [(image, mirrored + ((EV_MIRROR, n, poly.specular, 1.0, 1.0),))]
    else:
        events = [(src, beam.chain + ((EV_TRANSMIT, n, 0.0, poly.ior, poly.transmittance),)),
                  (image, mirrored + ((EV_REFLECT, n, 0.0, poly.ior, poly.transmittance),))]
    c = lit.representative_point()
    o, u, v = poly.frame
    centre = (o + c.x * u + c.y * v)[None]
    out = []
    for img, chain in events:
        b = Beam(img, poly, lit, chain, beam.light)
        if b.weight(travel(img, centre))[0] >= threshold:
            out.append(b)
    return out


def travel(src, x: np.ndarray) -> np.ndarray:
    """(m, 3) unit directions in which the source's light travels at points x (m, 3)."""
    if isinstance(src, DirectionalSource):
        return np.tile(src.direction, (len(x), 1))
    v = x - np.asarray(src.position, dtype=np.float64)
    return v / np.linalg.norm(v, axis=1)[:, None]


def _near(scene, planes: list) -> list:
    """The polygons not wholly outside one of the half-spaces (a quick cull before clipping)."""
    polygons, pad, eps = scene
    keep = np.ones(len(polygons), dtype=bool)
    for o, n in planes:
        keep &= np.any((pad - o) @ n > eps, axis=1)
    return [polygons[i] for i in np.nonzero(keep)[0]]


def _polygonal(g, min_area: float):
    """The polygonal part of a shapely geometry with its slivers dropped, or None."""
    if g is None or g.is_empty:
        return None
    parts = [q for q in shapely.get_parts(g) if isinstance(q, shapely.Polygon) and q.area > min_area]
    if not parts:
        return None
    return parts[0] if len(parts) == 1 else shapely.MultiPolygon(parts)


def plan_beams(scene, sources: list, depth: int, threshold: float, *, absorbing=frozenset()):
    """The scene's beam trace from ``sources`` (luminaires; the daylight's sun may be among
    them as a `DirectionalSource`), or None with the reason it is not traced. ``absorbing``:
    surface indices whose polygons only block beams, neither passing nor receiving them (glass
    solids and faceted mirrors, whose light radiosity.transport.illumination_maps carries).
    Returns (BeamTrace or None, reason str or None)."""
    from radiosity.scene.materials import has_specular

    if not has_specular(scene.materials):
        return None, "no mirror or pane in the scene"
    if not sources:
        return None, "no luminaire or sun in the scene"
    if depth < 1:
        return None, "specular_depth is 0"
    return trace_beams(scene_beam_polygons(scene, absorbing), sources, depth=depth, threshold=threshold), None
