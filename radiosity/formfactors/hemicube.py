"""Hemicube form factors: item-buffer rasterization with moderngl (Cohen and Greenberg, 1985).

For each receiving element we place a hemicube on its centroid (lifted off the surface by
tolerances.SURFACE_OFFSET) and render the patches into its five faces, writing patch id + 1 into
an unsigned-integer target (radiosity.formfactors.shaders). Each pixel carries a precomputed delta
form factor (radiosity.formfactors.hemicube_geometry); a row of F is the sum of the deltas per
patch id (radiosity.formfactors.kernels). Many hemicubes share one atlas framebuffer and one
readback; with planar mirrors the virtual worlds are walked as radiosity.formfactors.mirrors says.
"""

from __future__ import annotations

import numpy as np

from radiosity.scene import tolerances
from radiosity.formfactors.hemicube_geometry import delta_form_factors, face_frames, frustum, tangent_frames
from radiosity.formfactors.kernels import accumulate, accumulate_pass, cull
from radiosity.formfactors.mirrors import PassLog, walk_passes
from radiosity.formfactors.shaders import FRAGMENT, ITEM_FRAGMENT, ITEM_VERTEX, VERTEX


class HemicubeRenderer:
    """Renders hemicubes of one scene's patches; holds the GL objects (call `release`).

    triangles : (nt, 3, 3) float64 metres; triangle_patch : (nt,) int64 patch ids
    resolution : pixels across the top face; diagonal : scene diagonal, metres
    """

    def __init__(self, ctx, triangles, triangle_patch, n_patches, resolution, diagonal, *,
                 batch: int | None = None, mirrors=None, depth: int = 1, items=None,
                 panes=None, threshold: float = 0.0):
        """mirrors : None or (mirror_of_patch (np,) int64, [(point (3,) m, normal (3,),
        specular)] per planar mirror): render virtual mirror worlds up to ``depth`` bounces,
        dropping chains whose weight (product of specular reflectances) is below ``threshold``.
        panes : None or (np,) bool, the patches that are panes: a row that sees one (directly
        or through mirrors) is flagged (`rows_for` with ``panes=True``), not summed.
        items : radiosity.mesh.items.ItemGeometry: draw whole polygons whose fragments look up their
        patch (a few triangles instead of two per patch); ``triangles``/``triangle_patch`` are
        then ignored."""
        self.ctx = ctx
        if items is not None:
            triangles = items.triangles
        self.res = int(resolution)
        self.n_patches = int(n_patches)
        self.center = triangles.reshape(-1, 3).mean(axis=0)
        self.tris = (triangles - self.center).astype(np.float32)
        self.near = tolerances.HEMICUBE_NEAR * diagonal
        self.offset = tolerances.SURFACE_OFFSET * diagonal
        self.far = 2.0 * diagonal + self.near
        # an atlas of about 3 megapixels: one readback per batch of hemicubes
        self.batch = batch or max(1, min(256, 3_000_000 // (3 * self.res * self.res)))
        # at most 4096 px wide: rasterizers lose sub-pixel precision in larger targets
        self.cols = max(1, min(self.batch, 4096 // (3 * self.res)))
        self.rows = -(-self.batch // self.cols)
        self.weights = delta_form_factors(self.res)
        nt = len(self.tris)
        self.textures = []
        self.ibo = ctx.buffer(reserve=max(4, 5 * 3 * nt * 4), dynamic=True)
        if items is None:
            data = np.zeros(nt * 3, dtype=[("pos", np.float32, 3), ("id", np.uint32)])
            data["pos"] = self.tris.reshape(-1, 3)
            data["id"] = np.repeat(np.asarray(triangle_patch, dtype=np.uint32), 3)
            self.prog = ctx.program(vertex_shader=VERTEX, fragment_shader=FRAGMENT)
            self.vbo = ctx.buffer(data.tobytes())
            self.vao = ctx.vertex_array(self.prog, [(self.vbo, "3f4 1u4", "in_pos", "in_id")],
                                        index_buffer=self.ibo, index_element_size=4)
        else:
            data = np.zeros(nt * 3, dtype=[("pos", np.float32, 3), ("uv", np.float32, 2), ("rec", np.uint32)])
            data["pos"] = self.tris.reshape(-1, 3)
            data["uv"] = items.uv.reshape(-1, 2)
            data["rec"] = np.repeat(items.record, 3)
            self.prog = ctx.program(vertex_shader=ITEM_VERTEX, fragment_shader=ITEM_FRAGMENT)
            self.vbo = ctx.buffer(data.tobytes())
            self.vao = ctx.vertex_array(self.prog, [(self.vbo, "3f4 2f4 1u4", "in_pos", "in_uv", "in_rec")],
                                        index_buffer=self.ibo, index_element_size=4)
            self.textures = [self._records_texture(items.records), self._breaks_texture(items.breaks)]
            self.textures[0].use(location=0)
            self.textures[1].use(location=1)
            self.prog["records"].value = 0
            self.prog["breaks"].value = 1
        size = (self.cols * 3 * self.res, self.rows * self.res)
        self.color = ctx.renderbuffer(size, components=1, dtype="u4")
        self.depth_buffer = ctx.depth_renderbuffer(size)
        self.fbo = ctx.framebuffer(color_attachments=[self.color], depth_attachment=self.depth_buffer)
        self.prog["inv_far"].value = 1.0 / self.far
        self.proj_top = frustum(self.near, self.far, -self.near)
        self.proj_side = frustum(self.near, self.far, 0.0)
        self._idx = np.zeros(5 * 3 * nt, dtype=np.uint32)
        self._counts = np.zeros(5, dtype=np.int64)
        self._scratch = np.zeros(self.n_patches)
        self._touched = np.zeros(self.n_patches, dtype=np.int64)
        self.specular = mirrors is not None or panes is not None
        self.mirror_of_patch = -np.ones(self.n_patches, dtype=np.int64)
        self.mirror_s = np.zeros(1)
        self.planes = []
        if mirrors is not None and len(mirrors[1]):
            self.mirror_of_patch = np.asarray(mirrors[0], dtype=np.int64)
            self.planes = [(np.asarray(p0, float) - self.center, np.asarray(n, float))
                           for p0, n, _ in mirrors[1]]
            self.mirror_s = np.array([sv for _, _, sv in mirrors[1]], dtype=np.float64)
        self.pane_of_patch = (np.zeros(self.n_patches, dtype=bool) if panes is None
                              else np.asarray(panes, dtype=bool))
        self.depth = int(depth) if self.planes else 0
        self.threshold = float(threshold)
        self.passes = PassLog()
        if self.specular:
            W, H = self.color.size
            self._atlas = np.zeros((H, W), dtype=np.uint32)
            self._acc = np.zeros((self.batch, self.n_patches))
            # every pixel of the atlas and its delta form factor, tile after tile
            yy, xx = np.mgrid[0:H, 0:W]
            tile = (yy // self.res) * self.cols + xx // (3 * self.res)
            order = np.argsort(tile.ravel(), kind="stable")
            self._pix = order.astype(np.int64)
            self._pix_tile = tile.ravel()[order]
            self._pix_w = np.tile(self.weights, (self.rows, self.cols)).ravel()[order]
        self.triangles_drawn = 0
        self.hemicubes = 0
        self._check("setup")

    def _records_texture(self, records):
        """(nr, 8) uint32 as a 4096-wide RGBA32UI texture, two texels a record, row pairs."""
        nr = len(records)
        rows = -(-nr // 4096)
        img = np.zeros((2 * rows, 4096, 4), dtype=np.uint32)
        r = np.arange(nr)
        img[2 * (r // 4096), r % 4096] = records[:, :4]
        img[2 * (r // 4096) + 1, r % 4096] = records[:, 4:]
        tex = self.ctx.texture((4096, 2 * rows), 4, img.tobytes(), dtype="u4")
        tex.filter = (self.ctx.NEAREST, self.ctx.NEAREST)
        return tex

    def _breaks_texture(self, breaks):
        n = len(breaks)
        rows = max(1, -(-n // 4096))
        img = np.zeros(rows * 4096, dtype=np.float32)
        img[:n] = breaks
        tex = self.ctx.texture((4096, rows), 1, img.tobytes(), dtype="f4")
        tex.filter = (self.ctx.NEAREST, self.ctx.NEAREST)
        return tex

    def _check(self, where):
        err = self.ctx.error
        if err != "GL_NO_ERROR":
            raise RuntimeError(f"OpenGL error during hemicube {where}: {err}")

    def rows_for(self, centroids, normals, *, panes: bool = False):
        """Form-factor rows for receivers at ``centroids`` (k, 3) m facing ``normals`` (k, 3).

        Returns (indptr (k+1,) int64, indices (nnz,) int32, values (nnz,) float32,
        back (k,) float64 fraction of the hemisphere seeing back faces), and with ``panes``
        a fifth (k,) float64: the weight of each row that reached a pane (rows with any are
        incomplete: the caller recomputes them by ray trees).
        """
        k = len(centroids)
        back = np.zeros(k)
        pane = np.zeros(k)
        tangents = tangent_frames(normals)
        eyes = centroids + self.offset * normals - self.center
        frames = np.stack(face_frames(normals, tangents), axis=1)  # (k, 5, 3, 3)
        n_out = min(self.batch, k)
        W, H = self.color.size
        if not self.specular:
            out_i = np.zeros((n_out, self.n_patches), dtype=np.int64)
            out_v = np.zeros((n_out, self.n_patches), dtype=np.float64)
            out_c = np.zeros(n_out, dtype=np.int64)
            out_b = np.zeros(n_out)
            atlas = np.zeros((H, W), dtype=np.uint32)
        counts = np.zeros(k, dtype=np.int64)
        chunks_i, chunks_v = [], []
        for start in range(0, k, self.batch):
            stop = min(k, start + self.batch)
            n = stop - start
            if self.specular:
                c, ind, val, back[start:stop], pane[start:stop] = self._specular_batch(
                    eyes[start:stop], frames[start:stop])
                chunks_i.append(ind)
                chunks_v.append(val)
                counts[start:stop] = c
                continue
            self._render_batch(eyes[start:stop], frames[start:stop], plane=(0.0, 0.0, 0.0, 1.0), flip=False)
            self.fbo.read_into(atlas, components=1, dtype="u4", viewport=(0, 0, W, H))
            accumulate(atlas, self.weights, n, self.cols, self.res, self.n_patches,
                       self._scratch, self._touched, out_i, out_v, out_c, out_b)
            c = out_c[:n]
            keep = np.arange(self.n_patches)[None, :] < c[:, None]
            chunks_i.append(out_i[:n][keep].astype(np.int32))
            chunks_v.append(out_v[:n][keep].astype(np.float32))
            counts[start:stop] = c
            back[start:stop] = out_b[:n]
        self._check("rendering")
        indptr = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
        out = (indptr, np.concatenate(chunks_i) if chunks_i else np.zeros(0, np.int32),
               np.concatenate(chunks_v) if chunks_v else np.zeros(0, np.float32), back)
        return out + (pane,) if panes else out

    def _specular_batch(self, eyes, frames):
        """One batch with mirrors and/or panes: (counts (n,), indices, values, back (n,),
        pane (n,)) after walking the mirror passes (radiosity.formfactors.mirrors)."""
        n = len(eyes)
        W, H = self.color.size
        acc = self._acc[:n]
        acc[:] = 0.0
        back, pane = np.zeros(n), np.zeros(n)
        end = np.searchsorted(self._pix_tile, n)
        pix0, wts0 = self._pix[:end], self._pix_w[:end]

        def render(R, plane, flip, pix):
            tiles = None
            if pix is not None:
                width = W
                tiles = np.unique((pix // width // self.res) * self.cols + (pix % width) // (3 * self.res))
                self.passes.tile_renders += len(tiles)
            # a virtual world seen in a mirror: reflect the eye and the hemicube frames
            e = eyes @ R[:3, :3].T + R[:3, 3]
            f = frames @ R[:3, :3].T
            self._render_batch(e, f, plane=plane, flip=flip, tiles=tiles)
            self.fbo.read_into(self._atlas, components=1, dtype="u4", viewport=(0, 0, W, H))
            return self._atlas

        def deposit(atlas, pix, wts, real):
            cap = len(pix)
            o_pix = np.empty(cap, dtype=np.int64)
            o_w = np.empty(cap)
            o_m = np.empty(cap, dtype=np.int64)
            m = accumulate_pass(atlas, pix, wts, self.cols, self.res, real, self.mirror_of_patch,
                                self.mirror_s, self.pane_of_patch, acc, back, pane, o_pix, o_w, o_m)
            return o_pix[:m], o_w[:m], o_m[:m]

        walk_passes(render, pix0, wts0, self.planes, self.mirror_s, self.depth, self.threshold,
                    deposit, self.passes, self.offset)
        rows, cols = np.nonzero(acc)
        counts = np.bincount(rows, minlength=n)
        return (counts, cols.astype(np.int32), acc[rows, cols].astype(np.float32), back, pane)

    def _render_batch(self, eyes, frames, *, plane, flip: bool, tiles=None):
        """Draw the hemicubes at ``eyes`` (k, 3) with ``frames`` (k, 5, 3, 3) into the atlas,
        only the tiles ``tiles`` (int64 indices) where given, clipping behind ``plane`` (4,)."""
        ctx, res, h = self.ctx, self.res, self.res // 2
        self.prog["clip_plane"].value = tuple(float(x) for x in plane)
        self.prog["flip"].value = flip
        self.fbo.use()
        ctx.enable_only(ctx.DEPTH_TEST)
        ctx.scissor = None  # clear the whole atlas (a scissor box also limits the clear)
        self.fbo.clear(0.0, 0.0, 0.0, 0.0, depth=1.0)
        mvp_u, view_u = self.prog["mvp"], self.prog["view"]
        # all view and view-projection matrices of the batch at once: (k, 5, 4, 4), column-major
        k = len(eyes)
        view = np.zeros((k, 5, 4, 4))
        view[:, :, 0, :3] = frames[:, :, 0]
        view[:, :, 1, :3] = frames[:, :, 1]
        view[:, :, 2, :3] = -frames[:, :, 2]
        view[:, :, :3, 3] = -np.einsum("kfij,kj->kfi", view[:, :, :3, :3], eyes)
        view[:, :, 3, 3] = 1.0
        proj = np.stack([self.proj_top] + [self.proj_side] * 4)  # (5, 4, 4)
        mvp = np.einsum("fij,kfjl->kfil", proj, view)
        view_bytes = np.ascontiguousarray(view.transpose(0, 1, 3, 2), dtype=np.float32)
        mvp_bytes = np.ascontiguousarray(mvp.transpose(0, 1, 3, 2), dtype=np.float32)
        # viewport of each face inside a tile: top, +t, -t, +b, -b
        offsets = [(0, 0, res, res), (res, 0, res, h), (res, h, res, h),
                   (2 * res, 0, res, h), (2 * res, h, res, h)]
        for t in (range(k) if tiles is None else tiles.tolist()):
            ox = (t % self.cols) * 3 * res
            oy = (t // self.cols) * res
            cull(self.tris, eyes[t], frames[t], self._idx, self._counts)
            total = int(self._counts.sum())
            if total == 0:
                continue
            self.ibo.write(self._idx[:total])
            first = 0
            for f in range(5):
                count = int(self._counts[f])
                if count:
                    view_u.write(view_bytes[t, f])
                    mvp_u.write(mvp_bytes[t, f])
                    x, y, w, hh = offsets[f]
                    ctx.viewport = (ox + x, oy + y, w, hh)
                    ctx.scissor = (ox + x, oy + y, w, hh)
                    self.vao.render(vertices=count, first=first)
                first += count
            self.triangles_drawn += total // 3
            self.hemicubes += 1

    def release(self):
        for obj in (self.fbo, self.color, self.depth_buffer, self.vao, self.ibo, self.vbo, self.prog, *self.textures):
            obj.release()
