"""What `import blockdem` loads: its own modules, eagerly, and none of the heavy optional
dependencies (matplotlib, meshio, dask), which load inside the functions that use them."""

import subprocess
import sys
import types

import blockdem as bd

HEAVY = ("matplotlib", "meshio", "dask")


def test_import_leaves_heavy_dependencies_out():
    # A fresh interpreter: this one has matplotlib loaded by other tests already.
    probe = ("import sys, blockdem; "
             f"print(' '.join(m for m in {HEAVY!r} "
             "if any(k == m or k.startswith(m + '.') for k in sys.modules)))")
    done = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "", f"import blockdem loaded {done.stdout.strip()}"


def test_public_names_are_the_objects_not_modules():
    for name in ("plot", "plot_history", "save_figure", "cut", "Model"):
        assert not isinstance(getattr(bd, name), types.ModuleType), name
    assert bd.plot.__module__ == "blockdem.plot"
