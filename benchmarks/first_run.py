"""The first run on a new machine: the tunnel example with numba's cache empty, then warm.

Each round points NUMBA_CACHE_DIR at a new empty folder and runs README's first command,
`python examples/tunnel/tunnel.py`, twice in fresh processes: cold (numba compiles every
kernel and writes its cache) and warm (it loads them).  The cold run records numba's
"numba:compile" events, which numba broadcasts only for a function it compiles, so each
kernel's compile time is the time of its event: inclusive of the helpers and the
numba library functions (sorts, np.median, ...) compiled for it the first time in the
process.  The rounds alternate cold and warm runs so that both see the machine alike.

    python benchmarks/first_run.py                    # 3 rounds, this checkout
    python benchmarks/first_run.py --tree /path/to/other/checkout --rounds 2

The figure is the median over the rounds of cold / warm wall time, each round's two runs
taken minutes apart at most.

Writes benchmarks/results/first_run.json (every round's times, the per-kernel table of
each cold run, the load average) and prints the median cold and warm wall times, their
ratio and the per-kernel table of the median cold run.  Also checks that the cold run
left no cache files in the checkout's own __pycache__ folders (NUMBA_CACHE_DIR was
honoured) and whether blockdem said once, on standard error, that it was compiling.
"""

import argparse
import json
import os
import resource
import runpy
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
RESULTS = HERE / "results"
NOTICE_START = "blockdem: compiling numba kernels"


def record(script, argv, out):
    """Run `script` with the compile events recorded; the table goes to `out` (JSON)."""
    from numba.core import event

    stack, kernels = [], []

    class Recorder(event.Listener):
        def on_start(self, ev):
            stack.append(time.perf_counter())

        def on_end(self, ev):
            seconds = time.perf_counter() - stack.pop()
            func = ev.data["dispatcher"].py_func
            if not stack:            # a kernel called from Python, with all it compiled
                kernels.append({"kernel": f"{func.__module__}.{func.__qualname__}",
                                "args": str(ev.data["args"]), "seconds": seconds})

    event.register("numba:compile", Recorder())
    sys.argv = [script] + argv
    try:
        runpy.run_path(script, run_name="__main__")
    finally:
        Path(out).write_text(json.dumps(kernels))


def run(tree, cache, recorded, workdir):
    """Wall and CPU seconds of one run of the tunnel example in `tree`; its stderr; the
    per-kernel table when `recorded`."""
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache), PYTHONPATH=str(tree))
    script = str(tree / "examples" / "tunnel" / "tunnel.py")
    args = ["--out", str(workdir / "out")]
    table = workdir / "kernels.json"
    command = ([sys.executable, __file__, "--record", str(table), script] if recorded
               else [sys.executable, script])
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    done = subprocess.run(command + args, env=env, cwd=str(workdir), capture_output=True,
                          text=True)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if done.returncode:
        sys.exit(f"the tunnel example failed:\n{done.stderr}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    kernels = json.loads(table.read_text()) if recorded else None
    return {"wall_s": wall, "cpu_s": cpu, "load": os.getloadavg()[0],
            "notices": done.stderr.count(NOTICE_START), "kernels": kernels}


def caches_in(tree):
    return sorted(str(p) for p in (tree / "blockdem").rglob("*.nbi"))


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--tree", type=Path, default=HERE.parent,
                        help="checkout whose blockdem and tunnel example run (default: this one)")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--out", type=Path, default=RESULTS / "first_run.json")
    parser.add_argument("--record", nargs=argparse.REMAINDER, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.record:
        out, script, *rest = args.record
        return record(script, rest, out)
    tree = args.tree.resolve()
    own_before = caches_in(tree)
    rounds = []
    for _ in range(args.rounds):
        with tempfile.TemporaryDirectory() as work:
            work = Path(work)
            cache = work / "numba-cache"
            cache.mkdir()
            cold = run(tree, cache, True, work)
            warm = run(tree, cache, False, work)
        rounds.append({"cold": cold, "warm": warm})
        print(f"cold {cold['wall_s']:.1f} s (cpu {cold['cpu_s']:.1f}), warm "
              f"{warm['wall_s']:.1f} s (cpu {warm['cpu_s']:.1f}), load {warm['load']:.1f}",
              flush=True)
    stray = sorted(set(caches_in(tree)) - set(own_before))
    by_cold = sorted(rounds, key=lambda r: r["cold"]["wall_s"])
    middle = by_cold[(len(by_cold) - 1) // 2]
    cold_s = statistics.median(r["cold"]["wall_s"] for r in rounds)
    warm_s = statistics.median(r["warm"]["wall_s"] for r in rounds)
    ratio = statistics.median(r["cold"]["wall_s"] / r["warm"]["wall_s"] for r in rounds)
    compile_s = sum(k["seconds"] for k in middle["cold"]["kernels"])
    print(f"{tree}: cold {cold_s:.1f} s, warm {warm_s:.1f} s (medians of {args.rounds}); "
          f"cold / warm x{ratio:.2f} (median of the rounds); {compile_s:.1f} s compiling in "
          f"the median cold run; notice {middle['cold']['notices']} time(s) cold, "
          f"{middle['warm']['notices']} warm; cache files left in the checkout: {len(stray)}")
    for k in sorted(middle["cold"]["kernels"], key=lambda k: -k["seconds"]):
        print(f"  {k['seconds']:6.2f} s  {k['kernel']}")
    args.out.parent.mkdir(exist_ok=True)
    args.out.write_text(json.dumps({
        "tree": str(tree), "nproc": os.cpu_count(), "rounds": rounds,
        "median_cold_s": cold_s, "median_warm_s": warm_s, "median_ratio": ratio,
        "stray_cache_files": stray}, indent=1))


if __name__ == "__main__":
    main()
