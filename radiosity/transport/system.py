"""The solve stage: the light between the elements, behind one seam.

    H, B, record = solve(mesh, form_factors, first_shot, materials, settings)

Inputs
- mesh : `radiosity.mesh.build.Mesh` (ne elements in np patches);
- form_factors : the transport's operator; for the matrix method a
  `radiosity.formfactors.FormFactors` (F (ne, np) CSR float32, hidden (ne,) bool);
- first_shot : anything with ``direct`` (ne, C) float64 lux, the first shot the surfaces
  reflect (the luminaires' light straight and by way of mirrors and panes, the illumination
  maps', the daylight), and ``emit_direct`` (ne, C) lux or None, the emitting surfaces' direct
  light by shadow rays (None: the form factors carry the emitted light);
- materials : `Materials`, per material rho (nm, C) (the material rule's effective diffuse
  reflectance), emittance (nm, C) lm/m2, and the specular table per patch (or None);
- settings : `radiosity.scene.settings.Settings` (tolerance, method, max_sweeps).

Outputs: H (ne, C) float64 lux, the elements' irradiance (hidden elements 0); B (ne, C) float64
lm/m2, their radiosity B = E + rho H; record: the summary's "solver" block (method, iterations,
final_residual, error_estimate, converged, tolerance) and ``sweeps``, one count per call of
the patch solve (one: every channel at once; `CHANNELS_PER_SOLVE`).

C is any channel count: 3 (RGB), the spectral solve's 2 x bands (`radiosity.transport.spectral`),
or the daylight-only right-hand side of the daylight factors (the same system, no emission).

The matrix method (`matrix_solve`, Cohen et al. 1986's two levels): K = the area-weighted sum of
each patch's element rows; the first shot's patch means, reflected, are each patch's source
term; (I - rho K) B_p = E_p + rho first_p is solved on every channel at once
(`radiosity.transport.solve.solve_patches`: one sweep over K updates all channels), mirrors' unknowns rescaled
(`radiosity.transport.specular.primed_system`); then one gather to the elements,
H = F B_p + direct. With ``emit_direct`` the system is solved for the reflected radiosity
B - E (the form factors carry no emitted light) and B = E + rho H, H = F (B - E) + direct +
emit_direct.

Many right-hand sides (the annual path's daylight coefficients: a sky patch's white light per
channel triple) are solved directly where ``settings.method`` is "lu" (the caller's choice, for
patch counts a dense factorization takes: `DENSE_LIMIT`): (I - rho_c K) is LU-factored once per
distinct reflectance column and every channel sharing it solved at once.

A second transport plugs in beside the matrix one: `TRANSPORTS` maps the name of ``[solve]
transport`` to its solve function of the same signature (a Settings whose ``transport`` is not
one of them, "auto" before the pipeline has chosen, solves by the matrix): ``hierarchical``
(`hierarchical_solve`, `radiosity.transport.hierarchy`) reads the elements' own rays in place of
the rows. Each method's record carries summary.json's "transport" block (method, links,
links_per_element, bytes, rounds, error_estimate). `energy_balance` is the matrix method's flux bookkeeping.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from radiosity.transport.solve import energy_balance as flux_balance
from radiosity.transport.solve import gather_elements, patch_matrix, solve_patches


@dataclass(frozen=True)
class Materials:
    """The materials as the solve reads them: rho (nm, C) diffuse reflectance, emittance (nm, C)
    lm/m2, spec the specular table per patch (`radiosity.scene.materials.SpecularPatches`) or
    None."""

    rho: np.ndarray
    emittance: np.ndarray
    spec: object = None

    def dark(self) -> "Materials":
        """The same surfaces emitting nothing (the daylight-only right-hand side)."""
        return Materials(rho=self.rho, emittance=np.zeros_like(self.emittance), spec=self.spec)


def scene_materials(materials, spec=None) -> Materials:
    """`Materials` (RGB) of a scene's materials: the material rule's effective reflectance
    (glossy parts folded, `raytrace.optics.bsdf.effective_reflectance`) and the emittance."""
    from raytrace.optics.bsdf import effective_reflectance

    rho = np.array([effective_reflectance(m.reflectance, m.specular, m.roughness, m.transmittance)
                    for m in materials])
    return Materials(rho=rho, emittance=np.array([m.emittance for m in materials]), spec=spec)


@dataclass(frozen=True)
class Shot:
    """A first shot as `solve` reads it (module doc): direct (ne, C) lux, emit_direct (ne, C)
    lux or None."""

    direct: np.ndarray
    emit_direct: np.ndarray | None = None


def solve(mesh, form_factors, first_shot, materials: Materials, settings) -> tuple[np.ndarray, np.ndarray, dict]:
    """(H (ne, C) lux, B (ne, C) lm/m2, record) by the transport ``settings`` names (module
    doc)."""
    method = getattr(settings, "transport", "matrix")
    return TRANSPORTS.get(method, matrix_solve)(mesh, form_factors, first_shot, materials, settings)


#: the most patches the direct ("lu") method factors densely (a (np, np) float64 matrix: 128 MB)
DENSE_LIMIT = 4000


def matrix_solve(mesh, ff, first_shot, materials: Materials, settings) -> tuple[np.ndarray, np.ndarray, dict]:
    """The matrix method (module doc): every channel in one call of the patch solve
    (`CHANNELS_PER_SOLVE`), on one patch matrix K (or by LU factors where ``settings.method`` is
    "lu")."""
    direct = np.asarray(first_shot.direct)
    emit_direct = getattr(first_shot, "emit_direct", None)
    rho_m, emit_m = materials.rho, materials.emittance
    if settings.method == "lu":
        K = patch_matrix(ff.matrix, mesh.elem_patch, mesh.elem_area, ~ff.hidden, mesh.n_patches)
        return _dense(mesh, ff, K, direct, rho_m, emit_m, materials.spec, settings, emit_direct)
    K = patch_matrix(ff.matrix, mesh.elem_patch, mesh.elem_area, ~ff.hidden, mesh.n_patches)
    results = []

    def one_call(d, r, e, ed):
        result, h, b = _solve_group(mesh, ff, K, d, r, e, materials.spec, settings, ed)
        results.append(result)
        return result, h, b

    H, B, _ = solve_channels(one_call, direct, rho_m, emit_m, emit_direct)
    first = results[0]
    record = {"method": first.method, "iterations": max(r.iterations for r in results),
              "final_residual": max(r.residual for r in results),
              "error_estimate": max(r.error_bound for r in results),
              "converged": all(r.converged for r in results), "tolerance": settings.tolerance,
              "sweeps": [int(r.iterations) for r in results],
              "transport": matrix_record(ff, mesh, first.error_bound)}
    return H, B, record


def matrix_record(ff, mesh, error_estimate: float) -> dict:
    """summary.json "transport" of the matrix method: its stored form factors as the links."""
    F = ff.matrix
    nnz = int(F.nnz)
    return {"method": "matrix", "links": nnz, "links_per_element": nnz / max(mesh.n_elements, 1),
            "bytes": int(F.data.nbytes + F.indices.nbytes + F.indptr.nbytes), "rounds": 1,
            "error_estimate": float(error_estimate)}


def hierarchical_solve(mesh, leaf, first_shot, materials: Materials, settings) -> tuple[np.ndarray, np.ndarray, dict]:
    """The hierarchical method (`radiosity.transport.hierarchy`): ``leaf`` the elements' own rays
    (`radiosity.transport.hierarchy.stage.LeafRays`, in place of the form-factor rows); the
    hierarchy's kernels take three channels, so C channels are solved three at a time (each
    triple refines its own links)."""
    from radiosity.transport.hierarchy.stage import solve as solve_hierarchy

    results = []

    def one_call(d, r, e, ed):
        res, h, b = solve_hierarchy(mesh, leaf, d, r, e, materials.spec, settings, ed)
        results.append(res)
        return res, h, b

    H, B, sweeps = solve_channels(one_call, np.asarray(first_shot.direct), materials.rho, materials.emittance,
                                  getattr(first_shot, "emit_direct", None), per_call=3)
    first = results[0]
    record = {"method": first.method, "iterations": max(r.iterations for r in results),
              "final_residual": max(r.residual for r in results),
              "error_estimate": max(r.error_bound for r in results),
              "converged": all(r.converged for r in results), "tolerance": settings.tolerance,
              "sweeps": sweeps, "transport": first.record}
    return H, B, record


#: channels per call of the patch solve: None, all of them at once (one Gauss-Seidel pass over
#: the patch matrix per sweep for every channel: `radiosity.transport.solve`'s k-channel kernel;
#: three channels take the RGB kernels); 3, three at a time (the first version of the spectral
#: solve; benchmarks/spectral.py's baseline)
CHANNELS_PER_SOLVE = None


def solve_channels(solve, direct: np.ndarray, rho_m: np.ndarray, emit_m: np.ndarray,
                   emit_direct: np.ndarray | None = None, *, per_call: int | None = None):
    """Solve the system on every channel by ``solve(direct (ne, c), rho_m (nm, c), emit_m
    (nm, c), emit_direct (ne, c) or None) -> (SolveResult, H (ne, c), B (ne, c))`` (any channel
    count c): all C channels in one call, or ``per_call`` (default `CHANNELS_PER_SOLVE`) at a
    time, zero channels padding the last call. Returns (H (ne, C), B (ne, C), the sweeps of each
    call)."""
    per_call = CHANNELS_PER_SOLVE if per_call is None else per_call
    c = direct.shape[1]
    step = c if not per_call else int(per_call)
    pad = (-c) % step
    if pad:
        direct = np.concatenate([direct, np.zeros((len(direct), pad))], axis=1)
        rho_m = np.concatenate([rho_m, np.zeros((len(rho_m), pad))], axis=1)
        emit_m = np.concatenate([emit_m, np.zeros((len(emit_m), pad))], axis=1)
        if emit_direct is not None:
            emit_direct = np.concatenate([emit_direct, np.zeros((len(emit_direct), pad))], axis=1)
    H = np.zeros_like(direct)
    B = np.zeros_like(direct)
    sweeps = []
    for s in range(0, c + pad, step):
        sl = slice(s, s + step)
        result, h, b = solve(np.ascontiguousarray(direct[:, sl]), np.ascontiguousarray(rho_m[:, sl]),
                             np.ascontiguousarray(emit_m[:, sl]),
                             None if emit_direct is None else np.ascontiguousarray(emit_direct[:, sl]))
        H[:, sl], B[:, sl] = h, b
        sweeps.append(int(result.iterations))
    return H[:, :c], B[:, :c], sweeps


#: the transports behind `solve`, by the name of ``[solve] transport``
TRANSPORTS = {"matrix": matrix_solve, "hierarchical": hierarchical_solve}


def _patch_terms(mesh, ff, direct, rho_m, emit_m, spec):
    """(rho_p (np, C), the patches' source term E_p + rho_p first_p (np, C), their area (np,),
    0 where every element is hidden): the patch system's right-hand side (module doc)."""
    visible = ~ff.hidden
    w = mesh.elem_area * visible
    wsum = np.bincount(mesh.elem_patch, weights=w, minlength=mesh.n_patches)
    rho_p = rho_m[mesh.patch_material]
    emit_p = emit_m[mesh.patch_material]
    if spec is not None:
        from radiosity.transport.specular import primed_system

        # mirrors' unknowns are B_d / (1 - s): see radiosity.transport.specular
        rho_p, emit_p = primed_system(rho_p, emit_p, spec)
    # first shot: the direct light, reflected, is each patch's source term
    first = np.stack([np.bincount(mesh.elem_patch, weights=w * direct[:, c], minlength=mesh.n_patches)
                      for c in range(direct.shape[1])], axis=1) / np.maximum(wsum, 1e-300)[:, None]
    return rho_p, emit_p + rho_p * first, mesh.patch_area * (wsum > 0)


def _dense(mesh, ff, K, direct, rho_m, emit_m, spec, settings, emit_direct=None):
    """Every channel by LU factors of (I - rho_c K), one per distinct reflectance column:
    (H (ne, C), B (ne, C), record)."""
    from scipy.linalg import lu_factor, lu_solve

    if emit_direct is not None:
        H, _, record = _dense(mesh, ff, K, direct + emit_direct, rho_m, np.zeros_like(emit_m), spec, settings)
        return H, emit_m[mesh.elem_material] + rho_m[mesh.elem_material] * H, record
    if mesh.n_patches > DENSE_LIMIT:
        raise ValueError(f"{mesh.n_patches} patches is over the dense solve's {DENSE_LIMIT}")
    rho_p, E, area = _patch_terms(mesh, ff, direct, rho_m, emit_m, spec)
    Kd = K.toarray()
    B = np.empty_like(E)
    columns = {}
    for c in range(E.shape[1]):
        columns.setdefault(rho_p[:, c].tobytes(), []).append(c)
    for cols in columns.values():
        A = -rho_p[:, cols[0]:cols[0] + 1] * Kd
        A[np.diag_indices_from(A)] += 1.0
        B[:, cols] = lu_solve(lu_factor(A, check_finite=False), E[:, cols], check_finite=False)
    r = E + rho_p * np.asarray(K @ B) - B
    rel = float(np.max(np.abs(r)) / max(float(np.max(np.abs(B))), 1e-300)) if B.size else 0.0
    H, Be = gather_elements(ff.matrix, B, rho_m[mesh.elem_material], emit_m[mesh.elem_material], ~ff.hidden,
                            direct=direct)
    record = {"method": "lu", "iterations": 0, "final_residual": rel, "error_estimate": rel,
              "converged": bool(rel <= settings.tolerance), "tolerance": settings.tolerance,
              "sweeps": [0], "factorizations": len(columns)}
    return H, Be, record


def _solve_group(mesh, ff, K, direct, rho_m, emit_m, spec, settings, emit_direct=None):
    """A group of c channels of the patch system, solved in one call: (SolveResult, H (ne, c),
    B (ne, c)) (module doc); rho_m, emit_m (nm, c)."""
    if emit_direct is not None:
        zero = np.zeros_like(emit_m)
        result, H, _ = _solve_group(mesh, ff, K, direct + emit_direct, rho_m, zero, spec, settings)
        return result, H, emit_m[mesh.elem_material] + rho_m[mesh.elem_material] * H
    visible = ~ff.hidden
    rho_p, emit_p, area = _patch_terms(mesh, ff, direct, rho_m, emit_m, spec)
    result = solve_patches(K, rho_p, emit_p, area, tolerance=settings.tolerance, method=settings.method,
                           max_sweeps=settings.max_sweeps)
    H, B = gather_elements(ff.matrix, result.B, rho_m[mesh.elem_material],
                           emit_m[mesh.elem_material], visible, direct=direct)
    return result, H, B


def energy_balance(mesh, ff, direct, materials: Materials, H, B) -> dict:
    """The summary's "energy" record (lm, `radiosity.transport.solve.energy_balance`) of a
    solved scene: ``direct`` (ne, 3) lux the first shot the surfaces reflect, H, B (ne, 3). The
    light a mirror or a pane passes on (its specular reflectance; the pane's Fresnel slab
    reflectance and transmittance at normal incidence, `raytrace.optics.fresnel.slab`) is not
    absorbed there; what leaves the scene is F's missing row sum (``ff.rowsum`` (ne,) where the
    operator has it instead of a matrix: `radiosity.transport.zones.ZonedSolve`; the hierarchy's
    leaf rays: their ``closure``)."""
    from radiosity.scene.materials import MIRROR, PANE

    spec = materials.spec
    rho_e = materials.rho[mesh.elem_material]
    emit_e = materials.emittance[mesh.elem_material]
    # what each element's form factors sum to: its row; the zoned transport's sums of the rows kept
    # on the workers; the closure the hierarchy's links keep
    if getattr(ff, "rowsum", None) is not None:
        rowsum = ff.rowsum
    else:
        rowsum = ff.closure if getattr(ff, "matrix", None) is None else np.asarray(ff.matrix.sum(axis=1)).ravel()
    rho_kept = rho_e
    if spec is not None:
        from raytrace.optics.fresnel import slab

        k = spec.kind[mesh.elem_patch]
        R0, T0 = slab(1.0, spec.ior[mesh.elem_patch], spec.transmittance[mesh.elem_patch])
        passed = np.where(k == MIRROR, spec.specular[mesh.elem_patch], np.where(k == PANE, R0 + T0, 0.0))
        rho_kept = np.minimum(rho_e + passed[:, None], 1.0)
    return flux_balance(mesh.elem_area, emit_e, rho_kept, H, B, rowsum, ~ff.hidden, direct=direct)
