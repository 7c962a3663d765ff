"""Compiling the kernels: parallel kernels and their serial twins, and the notice of a
first compilation.

No stage of the cycle: the kernel modules declare their parallel kernels with
`parallel` instead of `njit(cache=True, parallel=True)`, and Model steps a model that
runs on one thread (below PARALLEL_MIN_BLOCKS blocks) with their twins, `serial(kernel)`.
numba compiles a parallel kernel slowly: it outlines every prange loop into a gufunc and
compiles that again.  A small model never needs it, so its first run compiles only the
twins.

A twin is the same Python function compiled without threads (prange is range), by
numba's nopython pipeline plus the IR simplification a parallel kernel gets (copy
propagation and dead code removal, `numba.core.ir_utils.simplify`): without it, every
array argument of a helper inlined by numba (inline='always') becomes a new variable with
its own reference count, incremented and decremented atomically in the inner loops.  It
computes in the same order as the parallel kernel on one thread, so the results are
bit-identical.  It has a name of its own (`<kernel>_serial`), so numba caches it in
files of its own: numba's cache index does not tell compile options apart.

The first time blockdem's kernels run on a machine (or after an upgrade) numba compiles
them, which takes far longer than the steps of a small model; `NOTICE` then goes to
standard error, once per process.  numba broadcasts its "numba:compile" event only for a
kernel it found no usable entry for in its cache, so the notice comes exactly when
compiling starts, and never when the cache is warm.
"""

import sys
import types

from numba import njit
from numba.core import event, ir_utils
from numba.core.compiler import CompilerBase, DefaultPassBuilder
from numba.core.compiler_machinery import FunctionPass, register_pass
from numba.core.typed_passes import NopythonRewrites

_TWINS = {}       # parallel kernel -> its serial twin


@register_pass(mutates_CFG=True, analysis_only=False)
class _Simplify(FunctionPass):
    """Copy propagation and dead code removal on the typed IR, as a parallel kernel's
    parfor passes do."""

    _name = "blockdem_simplify"

    def __init__(self):
        FunctionPass.__init__(self)

    def run_pass(self, state):
        ir_utils.simplify(state.func_ir, state.typemap, state.calltypes, state.metadata)
        return True


class _SerialCompiler(CompilerBase):
    """numba's nopython pipeline with _Simplify after its rewrites."""

    def define_pipelines(self):
        pm = DefaultPassBuilder.define_nopython_pipeline(self.state)
        pm.add_pass_after(_Simplify, NopythonRewrites)
        pm.finalize()
        return [pm]


def parallel(fn):
    """`njit(cache=True, parallel=True)(fn)`, with a serial twin (see `serial`)."""
    kernel = njit(cache=True, parallel=True)(fn)
    twin = types.FunctionType(fn.__code__, fn.__globals__, fn.__name__ + "_serial",
                              fn.__defaults__, fn.__closure__)
    twin.__qualname__ = fn.__qualname__ + "_serial"
    twin.__doc__ = f"{fn.__name__} on one thread (blockdem.jit.serial)."
    _TWINS[kernel] = njit(cache=True, pipeline_class=_SerialCompiler)(twin)
    return kernel


def serial(kernel):
    """The serial twin of a kernel made by `parallel`: the same arguments and results,
    bit-identical to the kernel on one thread, and quicker to compile."""
    return _TWINS[kernel]


# The time the first run of a script compiles blockdem's kernels: that of the tunnel
# example, measured by benchmarks/first_run.py (README gives the last figures).
FIRST_COMPILE_SECONDS = 20
NOTICE = (f"blockdem: compiling numba kernels for the first run on this machine (about "
          f"{FIRST_COMPILE_SECONDS} s, once; later runs load them from the cache)")


def is_kernel(dispatcher):
    """Whether a numba dispatcher compiles a function of blockdem's."""
    module = getattr(getattr(dispatcher, "py_func", None), "__module__", None) or ""
    return module == "blockdem" or module.startswith("blockdem.")


class FirstCompileNotice(event.Listener):
    """Writes NOTICE to `stream` (standard error by default) when the first of
    blockdem's kernels starts to compile, then never again."""

    def __init__(self, stream=None):
        self.stream = stream
        self.said = False

    def on_start(self, ev):
        if not self.said and is_kernel(ev.data["dispatcher"]):
            self.said = True
            print(NOTICE, file=self.stream or sys.stderr, flush=True)

    def on_end(self, ev):
        pass


event.register("numba:compile", FirstCompileNotice())
