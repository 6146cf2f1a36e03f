"""Figures drawn on another core: `FigureProcess`, a helper process that `radiosity analyze`
starts as it begins and that draws the grids' heat maps (`radiosity.results.heatmap.write_png`).

Why: matplotlib's import (about 0.45 s) and the heat maps' drawing (about 0.2 s each) are
single-threaded Python on the critical path of a cold ``analyze``, while the second core sits idle
through most of the solve (benchmarks/cli_cold.py). The helper is a fresh interpreter
(multiprocessing's "spawn": none of this process's threads, GL context or Embree scene is
inherited); it imports matplotlib and draws a throwaway map while the solve runs, then draws the
heat maps while the views' stills render.

Each figure is written atomically (raytrace.atomic) by whichever process draws it; `write`'s
``wait()`` returns once it is written and raises what the drawing raised, and the caller writes
report.json only after. Where the helper could not start, or has died, the figure is drawn here
(the same function: the same bytes).

Only a caller whose main module is import-safe may start one (spawn imports the main module
again: a script must keep its work under ``if __name__ == "__main__":``); the command line is.
"""

from __future__ import annotations

import os


class FigureProcess:
    """One helper process (a `concurrent.futures.ProcessPoolExecutor` of one spawned worker),
    warmed by `radiosity.results.heatmap.warm` as soon as it starts."""

    def __init__(self):
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        from radiosity.results import heatmap

        try:
            self._pool = ProcessPoolExecutor(max_workers=1, mp_context=multiprocessing.get_context("spawn"))
            self._pool.submit(heatmap.warm)
        except (OSError, RuntimeError):  # no process could be started (limits, a daemonic parent)
            self._pool = None

    @staticmethod
    def worthwhile() -> bool:
        """Whether this process may run on two cores or more (on one, the helper only competes)."""
        cores = os.sched_getaffinity(0) if hasattr(os, "sched_getaffinity") else range(os.cpu_count() or 1)
        return len(cores) >= 2

    def write(self, fn, /, **kwargs):
        """Start ``fn(**kwargs)`` (a module-level function; its arguments are pickled) in the
        helper. Returns ``wait()``: ``fn``'s result once it has run, raising what it raised; where
        the helper is not running, ``fn`` runs in this process when ``wait`` is called."""
        from concurrent.futures.process import BrokenProcessPool

        future = None
        if self._pool is not None:
            try:
                future = self._pool.submit(fn, **kwargs)
            except (BrokenProcessPool, RuntimeError):
                future = None

        def wait():
            if future is not None:
                try:
                    return future.result()
                except BrokenProcessPool:  # the helper died: draw it here (atomic writes: nothing half-written)
                    pass
            return fn(**kwargs)

        return wait

    def close(self, *, wait: bool = True) -> None:
        """Stop the helper once its queued figures are drawn (``wait`` False: without waiting for
        it to exit; a later ``close()`` joins it)."""
        if self._pool is not None:
            self._pool.shutdown(wait=wait)
            if wait:
                self._pool = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
