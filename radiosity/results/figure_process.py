"""Figures drawn on another core: `FigureProcess`, a helper process that `radiosity analyze`
starts before its own imports and that draws the grids' heat maps
(`radiosity.results.heatmap.write_png`).

Why: matplotlib's import (about 0.45 s) and the heat maps' drawing (about 0.2 s each) are
single-threaded Python on the critical path of a cold ``analyze``, while the second core sits idle
through the imports and most of the solve (benchmarks/cli_cold.py). The helper is a fresh
interpreter (multiprocessing's "spawn": none of this process's threads, GL context or Embree
scene is inherited); it imports matplotlib and draws a throwaway map while this process imports
and solves, then draws the heat maps while the views' stills render.

Each figure is written atomically (raytrace.atomic) by whichever process draws it; `write`'s
``wait()`` returns once it is written and raises what the drawing raised, and the caller writes
report.json only after. Where the helper could not start, or has died, the figure is drawn here
(the same function: the same bytes). `close` waits for figures asked for; a helper that was asked
for none (an analyze stopped by bad input) is stopped at once.

Only a caller whose main module is import-safe may start one (spawn imports the main module
again: a script must keep its work under ``if __name__ == "__main__":``); the command line is.
"""

from __future__ import annotations

import os
import traceback


class FigureProcess:
    """One spawned helper process, fed module-level functions and their keywords through a pipe
    (`write`), warmed by `radiosity.results.heatmap.warm` as soon as it starts."""

    def __init__(self):
        import multiprocessing

        self._next, self._done, self._asked, self._finished = 0, {}, 0, False
        try:
            ctx = multiprocessing.get_context("spawn")
            self._conn, child = ctx.Pipe()
            self._proc = ctx.Process(target=_serve, args=(child,), name="radiosity-figures", daemon=True)
            self._proc.start()
            child.close()
        except (OSError, RuntimeError, AssertionError):  # no process could be started (limits, a daemonic parent)
            self._conn = self._proc = None

    @staticmethod
    def worthwhile() -> bool:
        """Whether a helper would find room on a core: this process may run on two cores or more,
        and no more tasks are running right now (Linux's /proc/loadavg, this process among them)
        than there are cores. Where the cores are all busy the helper only competes: on the
        shared 2-core machine (benchmarks/cli_cold.py, the office's cold analyze against main's),
        at load average 4-5 it gave 0.90x of main's wall where staying off gave 0.78x; at 2.7 it
        gave 0.79x where staying off gave 0.87x. ``RADIOSITY_FIGURE_PROCESS`` = ``on`` or ``off``
        overrides."""
        forced = os.environ.get("RADIOSITY_FIGURE_PROCESS", "").strip().lower()
        if forced in ("on", "off"):
            return forced == "on"
        cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
        if cores < 2:
            return False
        try:
            with open("/proc/loadavg") as f:
                running = int(f.read().split()[3].split("/")[0])
        except (OSError, ValueError, IndexError):  # not Linux: the cores' count alone
            return True
        return running <= cores

    def write(self, fn, /, **kwargs):
        """Start ``fn(**kwargs)`` (a module-level function; it and its arguments are pickled) in
        the helper. Returns ``wait()``: ``fn``'s result once it has run, raising what it raised;
        where the helper is not running, ``fn`` runs in this process when ``wait`` is called."""
        job = self._next
        self._next += 1
        sent = False
        if self._conn is not None and not self._finished:
            try:
                self._conn.send((job, fn, kwargs))
                sent = True
                self._asked += 1
            except (OSError, EOFError):  # the helper has gone
                self._conn = None

        def wait():
            if sent:
                ok, value = self._result(job)
                if ok:
                    return value
                if value is not None:
                    exc, where = value
                    raise exc from RuntimeError(f"in the figure process:\n{where}")
            return fn(**kwargs)  # not sent, or the helper died before answering

        return wait

    def _result(self, job):
        """(True, result), (False, (exception, its traceback)) or (False, None) where the helper
        died first."""
        while job not in self._done:
            try:
                got, ok, value = self._conn.recv()
            except (OSError, EOFError, AttributeError):  # died (or closed): nothing more will come
                self._conn = None
                return False, None
            self._done[got] = (ok, value)
        self._asked -= 1
        return self._done.pop(job)

    def finish(self) -> None:
        """No more figures: the helper exits once those asked for are drawn (their ``wait`` still
        answers), while this process goes on; `close` joins it."""
        if self._conn is not None and not self._finished:
            self._finished = True
            try:
                self._conn.send(None)
            except (OSError, EOFError):
                pass

    def close(self) -> None:
        """Stop the helper: once the figures it was asked for are drawn (their ``wait`` still
        answers), or at once where it was asked for none."""
        if self._proc is None:
            return
        self.finish()
        if self._asked == 0:
            self._proc.terminate()  # warming only: it writes nothing
        self._proc.join()
        self._proc = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def _serve(conn) -> None:
    """The helper's loop: warm, then run each (job, fn, kwargs) received and answer (job, ok,
    result or exception) until None or the pipe's end. Ctrl-C is this process's caller's to
    handle (it closes the helper): ignored here, so no second traceback is printed."""
    import signal

    from radiosity.results import heatmap

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        heatmap.warm()
    except Exception:  # a figure that fails to draw says why when it is asked for
        pass
    while True:
        try:
            msg = conn.recv()
        except (EOFError, OSError):
            return
        if msg is None:
            return
        job, fn, kwargs = msg
        try:
            answer = (job, True, fn(**kwargs))
        except Exception as exc:  # handed to the caller's wait(), with where it happened
            answer = (job, False, (exc, traceback.format_exc()))
        try:
            conn.send(answer)
        except (OSError, EOFError):
            return
        except Exception as exc:  # an answer that does not pickle
            conn.send((job, False, (RuntimeError(f"{type(exc).__name__}: {exc}"), traceback.format_exc())))
