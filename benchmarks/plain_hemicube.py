"""The baseline: a straightforward moderngl item-buffer hemicube.

One hemicube per draw pass and per readback, the whole scene drawn into each of the five faces
(the GPU clips what lies outside), rows accumulated with numpy's bincount. This is what our
`radiosity.formfactors.hemicube` is measured against in benchmarks/hemicube_speed.py.
"""

from __future__ import annotations

import numpy as np

from radiosity.scene import tolerances
from radiosity.formfactors.hemicube_geometry import delta_form_factors, face_frames, frustum, tangent_frames
from radiosity.formfactors.shaders import FRAGMENT, VERTEX


class PlainHemicube:
    def __init__(self, ctx, triangles, triangle_patch, n_patches, resolution, diagonal):
        self.ctx, self.res, self.n_patches = ctx, resolution, n_patches
        self.center = triangles.reshape(-1, 3).mean(axis=0)
        self.near = tolerances.HEMICUBE_NEAR * diagonal
        self.offset = tolerances.SURFACE_OFFSET * diagonal
        self.far = 2.0 * diagonal + self.near
        data = np.zeros(len(triangles) * 3, dtype=[("pos", np.float32, 3), ("id", np.uint32)])
        data["pos"] = (triangles - self.center).reshape(-1, 3)
        data["id"] = np.repeat(np.asarray(triangle_patch, dtype=np.uint32), 3)
        self.prog = ctx.program(vertex_shader=VERTEX, fragment_shader=FRAGMENT)
        self.prog["inv_far"].value = 1.0 / self.far
        self.vbo = ctx.buffer(data.tobytes())
        self.vao = ctx.vertex_array(self.prog, [(self.vbo, "3f4 1u4", "in_pos", "in_id")])
        size = (3 * resolution, resolution)
        self.color = ctx.renderbuffer(size, components=1, dtype="u4")
        self.depth = ctx.depth_renderbuffer(size)
        self.fbo = ctx.framebuffer(color_attachments=[self.color], depth_attachment=self.depth)
        self.weights = delta_form_factors(resolution).ravel()
        self.proj = [frustum(self.near, self.far, -self.near)] + [frustum(self.near, self.far, 0.0)] * 4

    def rows_for(self, centroids, normals):
        res, h = self.res, self.res // 2
        frames = np.stack(face_frames(normals, tangent_frames(normals)), axis=1)
        eyes = centroids + self.offset * normals - self.center
        viewports = [(0, 0, res, res), (res, 0, res, h), (res, h, res, h), (2 * res, 0, res, h), (2 * res, h, res, h)]
        rows = np.zeros((len(centroids), self.n_patches), dtype=np.float32)
        for k in range(len(centroids)):
            self.fbo.use()
            self.ctx.enable_only(self.ctx.DEPTH_TEST)
            self.fbo.clear(depth=1.0)
            for f in range(5):
                right, up, fwd = frames[k, f]
                view = np.eye(4)
                view[0, :3], view[1, :3], view[2, :3] = right, up, -fwd
                view[:3, 3] = -view[:3, :3] @ eyes[k]
                self.prog["view"].write(view.T.astype(np.float32).tobytes())
                self.prog["mvp"].write((self.proj[f] @ view).T.astype(np.float32).tobytes())
                self.ctx.viewport = viewports[f]
                self.vao.render()
            ids = np.frombuffer(self.fbo.read(components=1, dtype="u4"), dtype=np.uint32)
            front = (ids > 0) & (ids < (1 << 31))
            rows[k] = np.bincount(ids[front] - 1, weights=self.weights[front],
                                  minlength=self.n_patches)
        return rows

    def release(self):
        for obj in (self.fbo, self.color, self.depth, self.vao, self.vbo, self.prog):
            obj.release()
