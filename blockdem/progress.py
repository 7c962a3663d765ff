"""The surroundings of a stepping loop: a tqdm progress bar, Ctrl-C that stops cleanly
at the end of a step, the number of threads the parallel kernels use, and the clock of
Model.time_stages.

Used by Model.run, Model.solve and Model.cycle around their loops; knows nothing of the
model beyond what it is told each step.
"""

import signal
import sys
import threading
import time

import numba
from tqdm.auto import tqdm

# Steps between updates of the bar (each update costs a few microseconds), and the
# least time (s) between redraws.
UPDATE_EVERY = 200
MIN_INTERVAL = 0.2


class Stepping:
    """Context of one stepping loop.

        with Stepping(total, "solve", show) as stepping:
            for ...:
                step()
                if stepping.tick(model.time, model.ratio):
                    break                      # Ctrl-C: the step just taken is complete

    total: the number of steps, or None when unknown (a solve stops when it converges).
    show: True, False, or None for "when standard error is a terminal".
    threads: threads for the parallel kernels during the loop (None: leave as is).  After the
    block, `interrupted` says whether Ctrl-C stopped the loop.
    """

    def __init__(self, total, what, show=None, threads=None):
        self.total, self.what = total, what
        self.threads = threads
        self._threads_before = None
        self.show = sys.stderr.isatty() if show is None else bool(show)
        self.interrupted = False
        self._count = 0
        self._bar = None
        self._previous = None

    def __enter__(self):
        if self.threads is not None:
            self._threads_before = numba.get_num_threads()
            numba.set_num_threads(self.threads)
        if self.show:
            self._bar = tqdm(total=self.total, desc=self.what, unit="step", leave=False,
                             dynamic_ncols=True, mininterval=MIN_INTERVAL)
        if threading.current_thread() is threading.main_thread():
            self._previous = signal.signal(signal.SIGINT, self._interrupt)
        return self

    def _interrupt(self, signum, frame):
        if self.interrupted:                  # a second Ctrl-C: stop at once
            raise KeyboardInterrupt
        self.interrupted = True

    def tick(self, time, ratio=None):
        """Count one step; returns True when the loop should stop (Ctrl-C)."""
        self._count += 1
        if self._bar is not None and self._count % UPDATE_EVERY == 0:
            self._bar.update(UPDATE_EVERY)
            info = {"t": f"{time:.4g} s"}
            if ratio is not None:
                info["ratio"] = f"{ratio:.2e}"
            self._bar.set_postfix(info, refresh=False)
        return self.interrupted

    def __exit__(self, *exc):
        if self._threads_before is not None:
            numba.set_num_threads(self._threads_before)
        if self._previous is not None:
            signal.signal(signal.SIGINT, self._previous)
        if self._bar is not None:
            self._bar.close()
        return False


def no_clock(stage):
    """The stage clock when nobody is timing: does nothing."""


class StageClock:
    """Adds the time since its last call to the stage named in this call."""

    def __init__(self, totals):
        self.totals = totals
        self.last = time.perf_counter()

    def __call__(self, stage):
        now = time.perf_counter()
        self.totals[stage] = self.totals.get(stage, 0.0) + now - self.last
        self.last = now
