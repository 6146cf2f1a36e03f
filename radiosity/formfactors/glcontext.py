"""Headless OpenGL contexts for the hemicube: EGL first, then OSMesa.

EGL gives the GPU where there is one and Mesa's llvmpipe on a CPU machine. OSMesa (Debian's
libosmesa6 through PyOpenGL) is the fallback: moderngl cannot find it on its own, so we create and
make current a core-profile context on a memory buffer and hand moderngl a loader for it.
"""

from __future__ import annotations

import os

from radiosity.scene.errors import BackendUnavailable

CONTEXT_CHAIN = ("egl", "osmesa")


def create_context(prefer: str | None = None):
    """Return ``(moderngl.Context, backend_name)``; ``prefer`` forces one of CONTEXT_CHAIN.

    Raises BackendUnavailable when no context can be made (the caller falls back to raycast).
    """
    chain = (prefer,) if prefer else CONTEXT_CHAIN
    env = os.environ.get("RADIOSITY_GL")  # lets tests and users force a context kind
    if prefer is None and env:
        chain = (env,)
    errors = []
    for kind in chain:
        try:
            if kind == "egl":
                return _egl(), "egl"
            if kind == "osmesa":
                return _osmesa(), "osmesa"
            errors.append(f"{kind}: unknown context kind")
        except Exception as exc:  # each GL stack fails in its own way
            errors.append(f"{kind}: {str(exc).splitlines()[0] if str(exc) else type(exc).__name__}")
    raise BackendUnavailable("no OpenGL context: " + "; ".join(errors))


def _egl():
    import moderngl

    return moderngl.create_standalone_context(backend="egl", require=330)


class _OSMesaLoader:
    """A current OSMesa context plus the loader interface moderngl.init_context expects."""

    def __init__(self):
        if "OpenGL" not in __import__("sys").modules:
            os.environ.setdefault("PYOPENGL_PLATFORM", "osmesa")
        elif os.environ.get("PYOPENGL_PLATFORM") != "osmesa":
            raise BackendUnavailable("PyOpenGL was already imported for another platform")
        from OpenGL import GL, arrays, osmesa

        import ctypes

        from OpenGL.platform import PLATFORM

        self._osmesa = osmesa
        self._get_proc = PLATFORM.GL.OSMesaGetProcAddress  # not wrapped by PyOpenGL
        self._get_proc.restype = ctypes.c_void_p
        self._get_proc.argtypes = [ctypes.c_char_p]
        attribs = [osmesa.OSMESA_FORMAT, osmesa.OSMESA_RGBA,
                   osmesa.OSMESA_DEPTH_BITS, 24,
                   osmesa.OSMESA_PROFILE, osmesa.OSMESA_CORE_PROFILE,
                   osmesa.OSMESA_CONTEXT_MAJOR_VERSION, 3,
                   osmesa.OSMESA_CONTEXT_MINOR_VERSION, 3, 0]
        self.ctx = osmesa.OSMesaCreateContextAttribs(attribs, None)
        if not self.ctx:
            raise BackendUnavailable("OSMesaCreateContextAttribs failed")
        self._buffer = arrays.GLubyteArray.zeros((4, 4, 4))
        if not osmesa.OSMesaMakeCurrent(self.ctx, self._buffer, GL.GL_UNSIGNED_BYTE, 4, 4):
            raise BackendUnavailable("OSMesaMakeCurrent failed")

    def load_opengl_function(self, name: str) -> int:
        ptr = self._get_proc(name.encode("ascii"))
        return int(ptr) if ptr else 0

    def release(self):
        if self.ctx:
            self._osmesa.OSMesaDestroyContext(self.ctx)
            self.ctx = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False


def _osmesa():
    import moderngl

    loader = _OSMesaLoader()
    moderngl.init_context(loader=loader)  # returns nothing; the context is moderngl's current one
    ctx = moderngl.get_context()
    ctx.extra = {"osmesa": loader}  # keep the OSMesa context alive as long as moderngl's
    return ctx


def renderer_name(ctx) -> str:
    info = ctx.info
    return f"{info.get('GL_RENDERER', '?')} ({info.get('GL_VERSION', '?')})"
