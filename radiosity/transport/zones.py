"""A building solved zone by zone on a Dask cluster: block Gauss-Seidel over the zones, the light
through the openings exchanged between rounds (Funkhouser 1996, group iterative methods).

The whole scene's system is B = E + rho (F B + direct), F (ne, np) the element-to-patch rows.
Cut into zones (`radiosity.mesh.zones.ZonePlan`), zone z's rows split into the columns of its own
patches and those of the others: B_z = E_z + rho_z (F_zz B_z + F_zw B_w + direct_z). A zone is a
sub-scene, its own patches and elements, whose first shot is its direct light plus what arrives
through the openings, F_zw B_w (lux): the light of the other zones' patches that its elements see
(through a door, a stair opening, a glazed partition). Each round solves every zone's sub-scene
through the solve seam (`radiosity.transport.system.solve`, so a zone is solved by whatever
transport ``[solve] transport`` names), zones that see each other one after the other
(Gauss-Seidel: a zone reads the values its neighbours got earlier in the same round), zones that
do not see each other side by side on the workers (a greedy colouring of the coupling graph).

Worker state: `build_zone` runs once per zone on a worker and keeps that zone's rows there
(`ZoneRows`: its elements' rows only, against every patch: the other zones' columns are non-zero
only where an opening shows them), so a worker holds one zone's form factors, not the
building's. The rounds send each zone the exchanged values of every patch (np, C) and get back
its own (m, C) and its elements' H and B. A worker lost mid-run: the scheduler recomputes its
zone's rows from the task's inputs on another worker (Dask keeps the lineage) and the round's
tasks are retried (``retries=``).

Stopping rule: the exchanged flux of zone z in a round, Phi_z = sum_e A_e Y(F_zw B_w)_e (lm),
is compared with the round before; the rounds stop when max_z |Phi_z - Phi_z'| / Phi_z
(`exchange_change`) is below ``settings.tolerance`` (`MAX_ROUNDS` at most). The exchanged value of a patch is what
F multiplies: its elements' area-weighted radiosity (less the emission where the emitting
surfaces' light comes by shadow rays, ``emit_direct``), a mirror's rescaled by 1 / (1 - s)
(`radiosity.transport.specular`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace

import numpy as np

from radiosity.transport.zone_parts import exchanged_flux, patch_means, rss, sub_mesh, sub_specular, worker_name

#: the most exchange rounds before the zoned solve reports it did not converge
MAX_ROUNDS = 60
#: a zone's exchanged flux is measured against at least this share of the largest zone's
FLUX_FLOOR = 1e-3


@dataclass
class ZoneRows:
    """One zone's part of the building, as a worker keeps it between rounds.

    zone : its index; elems (k,) int64 and patches (m,) int64: its elements and patches in the
    whole mesh; mesh : the zone's sub-scene (its patches and elements, renumbered); ff : its
    operator for the solve seam (F_zz (k, m) float32 CSR, hidden (k,) bool); outside : F_zw
    (k, np) float32 CSR, the columns of the other zones' patches (zero in its own); rowsum (k,):
    its rows' sums over every patch (the energy balance's escaped light); coupled : the zones
    whose patches it sees; stats : form-factor seconds, bytes (its rows' CSR arrays), worker,
    rss_bytes (the worker process's resident memory after the build) and rss_growth_bytes (what
    the build added to it), the form-factor stage's record.
    """

    zone: int
    elems: np.ndarray
    patches: np.ndarray
    mesh: object
    ff: object
    outside: object
    rowsum: np.ndarray
    coupled: tuple
    stats: dict = field(default_factory=dict)

    def summary(self) -> dict:
        """What the driver needs back from the worker (small): hidden, rowsum, coupled, stats."""
        return {"hidden": self.ff.hidden, "rowsum": self.rowsum, "coupled": self.coupled, **self.stats}


def build_zone(mesh, patch_zone: np.ndarray, zone: int, settings, backend: str, spec, *, gl=None,
               use_cache: bool = True, cache_folder=None) -> ZoneRows:
    """Zone ``zone``'s rows (its elements against every patch, the whole scene's geometry as
    the occluders), computed or read from the form-factor cache, kept as a `ZoneRows`. Runs on
    a worker; ``patch_zone`` (np,) int64 is the `ZonePlan`'s."""
    from scipy.sparse import csr_matrix

    from radiosity.formfactors import FormFactors
    from radiosity.formfactors.stage import form_factors

    t0, rss0 = time.perf_counter(), rss()
    elems = np.flatnonzero(patch_zone[mesh.elem_patch] == zone)
    patches = np.flatnonzero(patch_zone == zone)
    ff, record = form_factors(mesh, settings, backend=backend, specular=spec, use_cache=use_cache,
                              cache_folder=cache_folder, workers=1, gl=gl, elements=elems)
    F = ff.matrix.tocsr()
    own = np.zeros(mesh.n_patches, dtype=bool)
    own[patches] = True
    cols = F.tocoo()
    inside = own[cols.col]
    F_zz = csr_matrix(F[:, patches], dtype=np.float32)
    outside = csr_matrix((cols.data[~inside], (cols.row[~inside], cols.col[~inside])), shape=F.shape,
                         dtype=np.float32)
    coupled = tuple(int(z) for z in np.unique(patch_zone[cols.col[~inside]]))
    rowsum = np.asarray(F.sum(axis=1)).ravel()
    sub_ff = FormFactors(matrix=F_zz, back_fraction=ff.back_fraction, hidden=ff.hidden, backend=ff.backend,
                         renderer=ff.renderer, stats={})
    nbytes = sum(int(a.nbytes) for M in (F_zz, outside) for a in (M.data, M.indices, M.indptr))
    stats = {"form_factor_seconds": time.perf_counter() - t0, "bytes": nbytes,
             "worker": worker_name(), "rss_bytes": rss(), "rss_growth_bytes": rss() - rss0, "record": record}
    return ZoneRows(zone=zone, elems=elems, patches=patches, mesh=sub_mesh(mesh, elems, patches), ff=sub_ff,
                    outside=outside, rowsum=rowsum, coupled=coupled, stats=stats)


def solve_zone(rows: ZoneRows, values: np.ndarray, direct: np.ndarray, emit_direct, materials,
               settings) -> dict:
    """One round of one zone: its sub-scene solved (`radiosity.transport.system.solve`) with the
    light arriving through its openings, F_zw ``values`` (values (np, C): every patch's
    exchanged value, module doc), added to its first shot ``direct`` (k, C) lux. Returns H, B
    (k, C), its patches' new exchanged values (m, C), the exchanged flux (lm) and the solver's
    record."""
    from radiosity.transport.system import Shot, solve

    t0 = time.perf_counter()
    incoming = np.asarray(rows.outside @ values)
    spec = sub_specular(materials.spec, rows.patches)
    sub_materials = replace(materials, spec=spec)
    H, B, record = solve(rows.mesh, rows.ff, Shot(direct=direct + incoming, emit_direct=emit_direct),
                         sub_materials, settings)
    visible = ~rows.ff.hidden
    leaving = B - materials.emittance[rows.mesh.elem_material] if emit_direct is not None else B
    out = patch_means(rows.mesh, leaving, visible)
    if spec is not None:
        from radiosity.scene.materials import MIRROR

        out = out * np.where(spec.kind == MIRROR, 1.0 / np.maximum(spec.received, 1e-12), 1.0)[:, None]
    flux = exchanged_flux(rows.mesh.elem_area * visible, incoming)
    return {"H": H, "B": B, "values": out, "flux": flux, "record": record, "seconds": time.perf_counter() - t0,
            "worker": worker_name()}


def exchange_change(flux: np.ndarray, before: np.ndarray) -> float:
    """The exchange's relative change between two rounds: the largest over the zones of
    |Phi_z - Phi_z'| / Phi_z (flux, before: (nz,) lm), each zone's worst, not the building's sum
    (a dim room lit through its door converges as tightly as the bright room beside it). A zone
    receiving less than `FLUX_FLOOR` of the most any zone receives is measured against that
    floor (the leak of a crack is not a zone's light)."""
    scale = np.maximum(flux, FLUX_FLOOR * max(float(flux.max()), 0.0)) if len(flux) else flux
    diff = np.abs(flux - before)
    if not np.any(scale > 0):
        return 0.0 if not np.any(diff > 0) else 1.0
    return float(np.max(np.where(scale > 0, diff / np.where(scale > 0, scale, 1.0), 0.0)))


def colour_classes(coupled: list) -> list:
    """Zones grouped so that no two in a group see each other (greedy colouring, zones in
    order); ``coupled[z]``: the zones zone z sees. Returns a list of lists of zone indices."""
    n = len(coupled)
    nbrs = [set() for _ in range(n)]
    for z, seen in enumerate(coupled):
        for w in seen:
            if w != z:
                nbrs[z].add(w)
                nbrs[w].add(z)
    colour = [-1] * n
    for z in range(n):
        taken = {colour[w] for w in nbrs[z]}
        colour[z] = next(c for c in range(n) if c not in taken)
    return [[z for z in range(n) if colour[z] == c] for c in range(max(colour) + 1)] if n else []


class ZonedSolve:
    """The zoned transport on a Dask ``client``: `build` (each zone's rows on a worker), then
    `solve` (block Gauss-Seidel rounds, module doc) for each right-hand side the pipeline has
    (the light, and the daylight alone). ``hidden`` (ne,) and ``rowsum`` (ne,) are the whole
    mesh's, assembled from the zones' (what the first shot and the energy balance read)."""

    def __init__(self, client, mesh, plan, settings, backend, spec, *, gl=None, use_cache=True,
                 cache_folder=None, say=None, transport: str = "matrix"):
        self.client, self.mesh, self.plan, self.settings = client, mesh, plan, settings
        #: "matrix" (each zone's rows, `build_zone`) or "hierarchical" (each zone's own hierarchy,
        #: `radiosity.transport.zone_hierarchy`)
        self.transport = transport
        self.refined_with = {}  # (zone, key): the values a zone's links were refined under
        self.say = say or (lambda msg: None)
        self.backend = backend
        self.stats = {}  # what the summary reads of an operator (no mirror passes counted here)
        self.hidden = np.zeros(mesh.n_elements, dtype=bool)
        self.rowsum = np.zeros(mesh.n_elements)
        self.per_zone = []
        self.states = []
        self._build(spec, gl, use_cache, cache_folder)

    def _build(self, spec, gl, use_cache, cache_folder):
        from dask.distributed import wait

        client, plan = self.client, self.plan
        workers = sorted(client.scheduler_info().get("workers", {}))
        # the inputs once, under keys of their own (hash=False: the batch's and rows' convention)
        [shared_mesh] = client.scatter([self.mesh], broadcast=True, hash=False)
        self._shared = [shared_mesh]
        # each zone has a home worker, which builds its rows and runs its rounds (the tasks are
        # pinned there, loosely: a lost home's zone goes to another worker, rebuilt from lineage)
        self.home = [workers[z % len(workers)] if workers else None for z in range(plan.count)]
        self._build_args = (spec, gl, use_cache, cache_folder)
        self.states = [self._submit_build(z) for z in range(plan.count)]
        wait(self.states)
        summaries = client.gather([client.submit(_zone_summary, s, **self._pin(z), retries=2, pure=False)
                                   for z, s in enumerate(self.states)])
        self.coupled = [s["coupled"] for s in summaries]
        self.colours = colour_classes(self.coupled)
        cached = True
        for z, s in enumerate(summaries):
            elems = plan.elements(self.mesh, z)
            self.hidden[elems] = s["hidden"]
            self.rowsum[elems] = s["rowsum"]
            cached &= bool(s["record"].get("cached"))
            self.per_zone.append({"name": plan.names[z], "elements": int(len(elems)),
                                  "seconds": float(s["form_factor_seconds"]), "worker": s["worker"],
                                  "form_factor_seconds": float(s["form_factor_seconds"]), "solve_seconds": 0.0,
                                  "bytes": int(s["bytes"]), "rss_bytes": int(s["rss_bytes"]),
                                  "rss_growth_bytes": int(s["rss_growth_bytes"]),
                                  "patches": int(len(plan.patches(z))),
                                  "sees": [plan.names[w] for w in s["coupled"]]})
            if self.transport == "hierarchical":
                self.per_zone[-1].update({"links": 0, "links_per_element": 0.0, "rays": int(s["record"]["rays"])})
            self.say(f"zone {plan.names[z]}: {len(elems)} elements on {s['worker']}, "
                     f"{s['form_factor_seconds']:.1f} s, sees {', '.join(plan.names[w] for w in s['coupled']) or 'none'}")
        first = summaries[0]["record"] if summaries else {}
        self.record = {"backend": first.get("backend", self.backend), "renderer": first.get("renderer"),
                       "cached": cached, "zoned": True,
                       "bytes": int(sum(s["bytes"] for s in summaries)),
                       "seconds": max((p["form_factor_seconds"] for p in self.per_zone), default=0.0)}

    def _submit_build(self, z: int):
        """Zone ``z``'s `build_zone` task, on its home worker."""
        spec, gl, use_cache, cache_folder = self._build_args
        if self.transport == "hierarchical":
            from radiosity.transport.zone_hierarchy import build_zone_hierarchy

            return self.client.submit(build_zone_hierarchy, self._shared[0], self.plan.patch_zone, z, self.settings,
                                      **self._pin(z), retries=2, pure=False)
        return self.client.submit(build_zone, self._shared[0], self.plan.patch_zone, z, self.settings,
                                  self.backend, spec, gl=gl, use_cache=use_cache, cache_folder=cache_folder,
                                  **self._pin(z), retries=2, pure=False)

    def _rebuild(self, z: int):
        """Zone ``z``'s rows again, after its worker and what it held were lost beyond what the
        scheduler recovers (a cancelled task, "lost dependencies"): the mesh scattered afresh to
        the workers alive and the zone built on one of them."""
        from dask.distributed import Future

        alive = self.client.scheduler_info().get("workers", {})
        workers = sorted(alive)
        if self.home[z] not in alive and workers:
            self.home[z] = workers[z % len(workers)]
        old = self._shared[0]
        [self._shared[0]] = self.client.scatter([self.mesh], broadcast=True, hash=False)
        if isinstance(old, Future):
            old.release()
        self.states[z].release()
        self.states[z] = self._submit_build(z)

    def _round_result(self, z: int, future, resubmit):
        """The result of zone ``z``'s round task; where the task was cancelled or its worker
        killed (its rows lost with it), the zone is rebuilt and the task run again, twice at
        most."""
        from concurrent.futures import CancelledError

        from dask.distributed import KilledWorker

        for attempt in range(3):
            try:
                return future.result()
            except (CancelledError, KilledWorker):
                if attempt == 2:
                    raise
                self.say(f"zone {self.plan.names[z]}: its worker was lost; rebuilding its rows")
                self._rebuild(z)
                future = resubmit()
        raise AssertionError("unreachable")

    def _pin(self, z: int) -> dict:
        """submit()'s placement of zone ``z``'s tasks: on its home worker while that lives."""
        alive = self.client.scheduler_info().get("workers", {})
        if self.home[z] is None or self.home[z] not in alive:
            return {}
        return {"workers": [self.home[z]], "allow_other_workers": True}

    def _round_task(self, z: int, values, rhs, emit, materials, settings, key: str):
        """Zone ``z``'s round task on its home worker: `solve_zone` (its rows) or
        `solve_zone_hierarchy` (its hierarchy, kept per right-hand side ``key``)."""
        if self.transport == "hierarchical":
            from radiosity.transport.zone_hierarchy import solve_zone_hierarchy

            return self.client.submit(solve_zone_hierarchy, self.states[z], values, rhs, emit, materials, settings,
                                      light=key, refined_with=self.refined_with.get((z, key)), **self._pin(z),
                                      retries=2, pure=False)
        return self.client.submit(solve_zone, self.states[z], values, rhs, emit, materials, settings,
                                  **self._pin(z), retries=2, pure=False)

    def _refine_at_once(self, rhs, emits, values, materials, settings, key: str) -> np.ndarray:
        """Round 0 of the zones' hierarchies: every zone not yet refined for ``key`` refines its
        links under its own first shot, all zones side by side (no light is exchanged yet, so
        no zone waits on another); the rounds then mostly solve again on the kept links (a zone
        lit mainly through its openings refines again there, its light having grown). Returns
        the seconds per zone (nz,)."""
        sent = np.zeros_like(values)
        todo = [z for z in range(self.plan.count) if (z, key) not in self.refined_with]
        futures = {z: self._round_task(z, sent, rhs[z], emits[z], materials, settings, key) for z in todo}
        seconds = np.zeros(self.plan.count)
        for z, fut in futures.items():
            res = self._round_result(z, fut, lambda z=z: self._round_task(z, sent, rhs[z], emits[z], materials,
                                                                          settings, key))
            if res.get("refined"):
                self.refined_with[(z, key)] = sent
                self.per_zone[z]["refinements"] = self.per_zone[z].get("refinements", 0) + 1
            seconds[z] = res["seconds"]
            fut.release()
        if todo:
            self.say(f"zones' links refined side by side under their own first shots: "
                     f"{sum(1 for z in todo if (z, key) in self.refined_with)} of {len(todo)} zones lit")
        return seconds

    def solve(self, shot, materials, settings, *, key: str = "light") -> tuple[np.ndarray, np.ndarray, dict, dict]:
        """(H (ne, C) lux, B (ne, C) lm/m2, the solver's record, the zones' record) of the
        first shot ``shot`` (``direct``, ``emit_direct``) by block Gauss-Seidel rounds; ``key``
        names the right-hand side (a zone's hierarchy keeps links for each)."""
        plan, mesh = self.plan, self.mesh
        direct = np.asarray(shot.direct)
        emit_direct = getattr(shot, "emit_direct", None)
        C = direct.shape[1]
        H = np.zeros((mesh.n_elements, C))
        B = np.zeros((mesh.n_elements, C))
        values = np.zeros((mesh.n_patches, C))
        elems = [plan.elements(mesh, z) for z in range(plan.count)]
        patches = [plan.patches(z) for z in range(plan.count)]
        # a zone's first shot and a round's values go in its task's arguments, not scattered:
        # a task can be rerun from its arguments where a worker's scattered data dies with it
        rhs = [direct[e] for e in elems]
        emits = [emit_direct[e] if emit_direct is not None else None for e in elems]
        flux_prev = None
        change, rounds, records = 1.0, 0, [None] * plan.count
        solve_seconds = np.zeros(plan.count)
        history = []
        if self.transport == "hierarchical":
            solve_seconds += self._refine_at_once(rhs, emits, values, materials, settings, key)
        while rounds < MAX_ROUNDS:
            rounds += 1
            flux = np.zeros(plan.count)
            for group in self.colours:
                sent = values.copy()
                futures = {z: self._round_task(z, sent, rhs[z], emits[z], materials, settings, key) for z in group}
                for z, fut in futures.items():
                    res = self._round_result(z, fut, lambda z=z: self._round_task(
                        z, sent, rhs[z], emits[z], materials, settings, key))
                    if res.get("refined"):
                        self.refined_with[(z, key)] = sent
                    if "links" in res:  # a zone's hierarchy: its links, and the memory they took
                        p = self.per_zone[z]
                        p.update({"links": res["links"], "links_per_element": res["links_per_element"],
                                  "bytes": int(res["bytes"])})
                        p["refinements"] = p.get("refinements", 0) + int(bool(res["refined"]))
                        p["rss_growth_bytes"] += max(0, int(res["rss_bytes"]) - p["rss_bytes"])
                        p["rss_bytes"] = max(p["rss_bytes"], int(res["rss_bytes"]))
                    H[elems[z]], B[elems[z]] = res["H"], res["B"]
                    values[patches[z]] = res["values"]
                    flux[z] = res["flux"]
                    records[z] = res["record"]
                    solve_seconds[z] += res["seconds"]
                    self.per_zone[z]["worker"] = res["worker"]  # where it runs now (a lost home's moved)
                    fut.release()
            total = float(flux.sum())
            if flux_prev is not None:
                change = exchange_change(flux, flux_prev)
            history.append(change)
            self.say(f"exchange round {rounds}: {total:.1f} lm through the openings, change {change:.2e}")
            flux_prev = flux
            if change < settings.tolerance:
                break
        for z in range(plan.count):
            self.per_zone[z]["solve_seconds"] += float(solve_seconds[z])
            self.per_zone[z]["seconds"] += float(solve_seconds[z])
        done = [r for r in records if r is not None]
        solver = {"method": done[0]["method"] if done else settings.method,
                  "iterations": int(sum(r["iterations"] for r in done)),
                  "final_residual": max((r["final_residual"] for r in done), default=0.0),
                  "error_estimate": max([*(r["error_estimate"] for r in done), change]),
                  "converged": bool(change < settings.tolerance and all(r["converged"] for r in done)),
                  "tolerance": settings.tolerance, "sweeps": [int(r["iterations"]) for r in done]}
        if self.transport == "hierarchical":  # summary.json "transport": the zones' links together
            links = int(sum(p["links"] for p in self.per_zone))
            solver["transport"] = {"method": "hierarchical", "zoned": True, "links": links,
                                   "links_per_element": links / max(int((~self.hidden).sum()), 1),
                                   "bytes": int(sum(p["bytes"] for p in self.per_zone)), "rounds": rounds,
                                   "error_estimate": solver["error_estimate"]}
        zones = {"count": plan.count, "rounds": rounds, "change": change, "method": plan.method,
                 "history": history, "converged": bool(change < settings.tolerance),
                 "exchanged_lm": float(flux_prev.sum()) if flux_prev is not None else 0.0,
                 "per_zone": [dict(p) for p in self.per_zone]}
        return H, B, solver, zones

    def release(self):
        """Let go of the zones' rows on the workers."""
        for f in [*self.states, *self._shared]:
            f.release()
        self.states = []


def _zone_summary(state) -> dict:
    """A zone state's `summary` (rows or hierarchy), run where the state lives."""
    return state.summary()
