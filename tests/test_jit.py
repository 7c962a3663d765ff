"""blockdem.jit: serial twins of the parallel kernels, and the notice of a first compile."""

import hashlib
import io
import os
import subprocess
import sys

import numpy as np
import pytest
from numba.core import event

import blockdem as bd
import blockdem.kernels
from blockdem import jit


def _compile_event(dispatcher):
    return event.Event("numba:compile", event.EventStatus.START,
                       data={"dispatcher": dispatcher, "args": (), "return_type": None})


def test_notice_comes_once_and_only_for_blockdem_kernels():
    out = io.StringIO()
    notice = jit.FirstCompileNotice(out)

    class Foreign:
        @staticmethod
        def py_func():
            pass
    Foreign.py_func.__module__ = "someone_else"

    notice.on_start(_compile_event(Foreign))
    assert out.getvalue() == ""
    notice.on_start(_compile_event(blockdem.kernels.PARALLEL.narrow_phase))
    notice.on_start(_compile_event(jit.serial(blockdem.kernels.PARALLEL.coulomb)))
    assert out.getvalue() == jit.NOTICE + "\n"


CALL_A_KERNEL = """
import numpy as np
from blockdem.contact.broad import max_travel
z = np.zeros((1, 2))
max_travel(z, np.zeros(1), z, np.zeros(1), np.zeros(1), np.zeros(1, dtype=np.int64))
"""


def test_notice_on_a_cold_cache_only(tmp_path):
    """A process that compiles a kernel says so once; the next, which finds it in the
    cache, says nothing."""
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path))
    runs = [subprocess.run([sys.executable, "-c", CALL_A_KERNEL], env=env, capture_output=True,
                           text=True, check=True).stderr for _ in range(2)]
    assert runs[0].count(jit.NOTICE) == 1
    assert jit.NOTICE not in runs[1]


TWIN_MODULE = """
from numba import prange
from blockdem.jit import parallel


@parallel
def doubled(x, out):
    total = 0.0
    for i in prange(len(x)):
        out[i] = 2.0 * x[i]
        total += out[i]
    return total
"""

USE_BOTH = """
import numpy as np
import twin_module
from blockdem.jit import serial
kernel = twin_module.doubled
twin = serial(kernel)
x = np.arange(5.0)
a, b = np.empty(5), np.empty(5)
print(kernel(x, a), twin(x, b), (a == b).all(), twin.py_func.__qualname__,
      len(kernel.stats.cache_hits), len(twin.stats.cache_hits))
"""


def test_serial_twin_is_cached_apart_from_its_kernel(tmp_path):
    """The twin and the parallel kernel keep cache files of their own: a second process
    loads both from the cache, each its own."""
    (tmp_path / "twin_module.py").write_text(TWIN_MODULE)
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"),
               PYTHONPATH=os.pathsep.join([str(tmp_path)] + sys.path))
    runs = [subprocess.run([sys.executable, "-c", USE_BOTH], env=env, capture_output=True,
                           text=True, check=True, cwd=tmp_path).stdout.split()
            for _ in range(2)]
    assert runs[0][:4] == ["20.0", "20.0", "True", "doubled_serial"]
    assert runs[0][4:] == ["0", "0"]             # compiled in the first process
    assert runs[1] == runs[0][:4] + ["1", "1"]   # both loaded in the second
    indexes = sorted(p.name for p in (tmp_path / "cache").rglob("*.nbi"))
    assert [name.split("-")[0] for name in indexes] == ["twin_module.doubled",
                                                        "twin_module.doubled_serial"]


def _stepped_hash():
    model = bd.Model(joint=bd.Coulomb(friction=35.0, cohesion=1e4, tension=1e4))
    model.add_block([(-1, -1), (9, -1), (9, 0), (-1, 0)], fixed=True)
    model.add_blocks(bd.cut(bd.box(0, 0, 8, 3), [
        bd.JointSet(dip=0, spacing=0.5), bd.JointSet(dip=90, spacing=1.0, trace=2.0, gap=0.5)]))
    model.add_disc((4.0, 3.6), 0.5)
    model.cycle(200)
    model.excavate(bd.box(-0.5, 2.5, 8.5, 3.05))          # the top course
    model.solve(ratio=1e-2, max_steps=300)
    h = hashlib.sha256()
    for a in (model.position, model.angle, model.velocity, model.spin, model.contacts.fn,
              model.contacts.fs, np.array([model.energy["balance"]])):
        h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()


@pytest.mark.filterwarnings("ignore:Model.solve")     # a 300-step cap, on purpose
def test_serial_twins_step_as_the_parallel_kernels_on_one_thread(monkeypatch):
    twins = _stepped_hash()
    monkeypatch.setattr(blockdem.kernels, "SERIAL", blockdem.kernels.PARALLEL)
    assert _stepped_hash() == twins


def test_every_parallel_kernel_has_a_twin_of_its_own():
    for kernel, twin in zip(blockdem.kernels.PARALLEL, blockdem.kernels.SERIAL):
        assert twin is jit.serial(kernel) and twin is not kernel
        assert twin.py_func.__code__ is kernel.py_func.__code__
        assert twin.py_func.__qualname__ == kernel.py_func.__qualname__ + "_serial"
        assert not twin.targetoptions.get("parallel")
