"""Throughput of the calculation cycle: contact-steps and block-steps per second.

Two scenes per size (SPEC section 5):

    rock   a square rock mass cut by two joint sets (dips 30 and 120 deg, spacing
           0.8 m) into about `size` blocks, fixed base, rollers on the sides, gravity;
    wall   a staggered wall of 1.0 m x 0.5 m bricks in a box (fixed floor and side
           walls), gravity, friction 0.6.

Each (scene, size) runs in a fresh subprocess, so that its peak resident memory is its
own and the time of its first step (loading numba's cached machine code) is that of a
fresh process.  There it times the set-up (cut, add_blocks), the first step, then after
a warm-up about --budget seconds of steps on 1 thread and on 2 threads, in three equal
windows of which the fastest gives the figures (all are kept), with the split of a step
by stage of the cycle (Model.stage_times, over all windows).  The scaling figure (cost
per block-step at the largest size over the smallest, 1 thread) comes from one more
process per scene that builds both sizes and steps them in alternate windows, so that
a machine whose neighbours come and go over the minutes of the run treats both alike.

    python benchmarks/throughput.py                  # 1k, 4k, 16k, 64k blocks
    python benchmarks/throughput.py --quick          # 1k only: a smoke test
    python benchmarks/throughput.py --sizes 1000 4000 --budget 3

Writes benchmarks/results/throughput.json and throughput.png (time per block-step
against blocks, log-log) and prints one summary line.  Times are measured, never
checked: they depend on the machine and on whatever else runs on it (the load average
is recorded with each figure).
"""

import argparse
import json
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
RESULTS = HERE / "results"
SIZES = (1000, 4000, 16000, 64000)
SCENES = ("rock", "wall")
THREADS = (1, 2)
STAGES = ("broad", "narrow", "law", "sum", "integrate", "checks")
WARMUP_STEPS = 10        # per thread count, before anything is timed
PROBE_STEPS = 5          # timed to choose the number of measured steps
MIN_STEPS, MAX_STEPS = 12, 5000
# The measured steps run in this many equal windows, and the fastest window is the
# figure (as timeit takes the best of its repeats): on a shared machine the slow ones
# measure the neighbours.  All windows are kept in the JSON.
WINDOWS = 3
# Alternate windows of each of the two sizes in the paired scaling measurement.
PAIR_ROUNDS = 5


# ---------------------------------------------------------------- one scene, one size
def measure(scene, size, budget):
    """Everything about one scene of one size, in this (fresh) process; returns a dict."""
    started = time.perf_counter()
    import numba

    import blockdem  # noqa: F401  (its import time is part of a fresh process's start)
    import scenes
    imported = time.perf_counter()
    rss_import = _rss_now()

    t = time.perf_counter()
    model, generated = _build(scene, size)
    built = time.perf_counter()
    rss_built, peak_built = _rss_now(), _peak_mb()

    model.threads = 1
    t0 = time.perf_counter()
    model.cycle(1)
    first_step = time.perf_counter() - t0
    for threads in THREADS:
        model.threads = threads
        model.cycle(WARMUP_STEPS)
    model.threads = 1
    t0 = time.perf_counter()
    model.cycle(PROBE_STEPS)
    per_step = (time.perf_counter() - t0) / PROBE_STEPS
    steps = int(min(MAX_STEPS, max(MIN_STEPS, budget / per_step)))

    n_free = int((~model.fixed).sum())
    runs = {}
    for threads in THREADS:
        model.threads = threads
        before = len(model.contacts)
        load = scenes.load()
        model.time_stages(True)
        windows = []
        for _ in range(WINDOWS):
            t0 = time.perf_counter()
            model.cycle(steps // WINDOWS)
            windows.append((time.perf_counter() - t0) / (steps // WINDOWS))
        stages = model.stage_times
        model.time_stages(False)
        table = model.contacts
        contacts = 0.5 * (before + len(table))
        step = min(windows)          # the window least disturbed by the rest of the machine
        done = WINDOWS * (steps // WINDOWS)
        runs[str(threads)] = {
            "threads": threads,
            "steps": done,
            "seconds": sum(windows) * (steps // WINDOWS),
            "load": load,
            "contacts": contacts,
            "touching": int((table.fn > 0).sum()),
            "step_s": step,
            "window_step_s": windows,
            "contact_steps_per_s": contacts / step,
            "block_steps_per_s": model.n_blocks / step,
            "block_step_s": step / model.n_blocks,
            "stage_step_s": {k: stages.get(k, 0.0) / done for k in STAGES},
        }
    peak = _peak_mb()
    return {
        "scene": scene,
        "size": size,
        "blocks": int(model.n_blocks),
        "free_blocks": n_free,
        "numba_threads": numba.config.NUMBA_NUM_THREADS,
        "threading_layer": _threading_layer(numba),
        "import_s": imported - started,
        "generate_s": generated - t,
        "add_blocks_s": built - generated,
        "setup_s": built - t,
        "first_step_s": first_step,
        "dt": model.dt,
        "runs": runs,
        "peak_rss_mb": peak,
        "rss_after_import_mb": rss_import,
        "rss_after_setup_mb": rss_built,
        "peak_setup_mb": peak_built,
        "rss_end_mb": _rss_now(),
        "kb_per_block": (peak - rss_import) * 1024.0 / model.n_blocks,
        # what stepping adds over the built model (contacts, buffers, rollback copy)
        "kb_per_block_stepping": (_rss_now() - rss_built) * 1024.0 / model.n_blocks,
    }


def _build(scene, size):
    """(model of `scene` with about `size` blocks, the time its geometry was ready)."""
    import scenes

    if scene == "rock":
        polygons = scenes.rock_polygons(size)
        generated = time.perf_counter()
        model = scenes.rock_model(polygons)
    else:
        bricks, walls = scenes.wall_layout(size)
        generated = time.perf_counter()
        model = scenes.wall_model(bricks, walls)
    model.progress = False
    return model, generated


def measure_pair(scene, small, large, budget):
    """Time per block-step on 1 thread of two sizes of a scene built in one process and
    stepped in alternate windows (PAIR_ROUNDS of each), so that both see the same state
    of the machine: the scaling figure.  The sizes measured one after the other, minutes
    apart, also give a ratio, but one that moves with the machine's neighbours."""
    models = {size: _build(scene, size)[0] for size in (small, large)}
    steps, windows = {}, {}
    for size, model in models.items():
        model.threads = 1
        model.cycle(WARMUP_STEPS)
        t0 = time.perf_counter()
        model.cycle(PROBE_STEPS)
        per_step = (time.perf_counter() - t0) / PROBE_STEPS
        steps[size] = int(min(MAX_STEPS, max(MIN_STEPS, budget / PAIR_ROUNDS / per_step)))
        windows[size] = []
    for _ in range(PAIR_ROUNDS):
        for size, model in models.items():
            t0 = time.perf_counter()
            model.cycle(steps[size])
            windows[size].append((time.perf_counter() - t0) / steps[size] / model.n_blocks)
    best = {size: min(w) for size, w in windows.items()}
    return {"scene": scene, "blocks": {str(s): int(m.n_blocks) for s, m in models.items()},
            "steps": {str(s): n for s, n in steps.items()},
            "window_block_step_s": {str(s): w for s, w in windows.items()},
            "block_step_s": {str(s): b for s, b in best.items()},
            "ratio": best[large] / best[small]}


def _peak_mb():
    """Peak resident memory of this process so far (MB; ru_maxrss is in kB on Linux)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def _rss_now():
    """Resident memory of this process now (MB), from /proc (0 where there is none)."""
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    return 0.0


def _threading_layer(numba):
    try:
        return numba.threading_layer()
    except ValueError:       # no parallel kernel has run yet
        return None


# ---------------------------------------------------------------- driver
def run_one(scene, size, budget, pair_with=None):
    """measure() (measure_pair() with pair_with, the larger size) in a fresh
    interpreter; returns its dict."""
    cmd = [sys.executable, str(Path(__file__).resolve()), "--worker", scene, str(size),
           "--budget", str(budget)] + ([] if pair_with is None else ["--pair", str(pair_with)])
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(
        [str(HERE)] + [p for p in [os.environ.get("PYTHONPATH")] if p]))
    done = subprocess.run(cmd, capture_output=True, text=True, env=env)
    lines = [line for line in done.stdout.splitlines() if line.startswith("RESULT ")]
    if done.returncode or not lines:
        raise RuntimeError(f"{scene} {size}: worker failed (exit {done.returncode}):\n"
                           f"{done.stderr[-3000:]}")
    return json.loads(lines[-1][len("RESULT "):])


def scaling(rows, pairs=()):
    """Time per block-step at the largest size over that at the smallest, per scene and
    thread count (1.0: perfectly linear cost per step), as measured one after the other;
    and per scene on 1 thread from the paired measurement (measure_pair)."""
    out = {f"{p['scene']}/1 paired": {"from_blocks": min(p["blocks"].values()),
                                      "to_blocks": max(p["blocks"].values()),
                                      "ratio": p["ratio"]} for p in pairs}
    for scene in SCENES:
        mine = sorted((r for r in rows if r["scene"] == scene), key=lambda r: r["blocks"])
        if len(mine) < 2:
            continue
        for threads in THREADS:
            k = str(threads)
            out[f"{scene}/{threads}"] = {
                "from_blocks": mine[0]["blocks"], "to_blocks": mine[-1]["blocks"],
                "ratio": mine[-1]["runs"][k]["block_step_s"] / mine[0]["runs"][k]["block_step_s"]}
    return out


def plot(rows, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.6))
    styles = {"rock": "o", "wall": "s"}
    colours = {1: "tab:blue", 2: "tab:orange"}
    for scene in SCENES:
        mine = sorted((r for r in rows if r["scene"] == scene), key=lambda r: r["blocks"])
        if not mine:
            continue
        for threads in THREADS:
            x = [r["blocks"] for r in mine]
            y = [r["runs"][str(threads)]["block_step_s"] * 1e6 for r in mine]
            ax.plot(x, y, marker=styles[scene], color=colours[threads],
                    linestyle="-" if scene == "rock" else "--",
                    label=f"{'jointed rock' if scene == 'rock' else 'brick wall'}, "
                          f"{threads} thread{'s' if threads > 1 else ''}")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("blocks")
    ax.set_ylabel("time per block-step (µs)")
    ax.set_title("blockdem throughput (flat line: cost linear in blocks)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def summary(rows, scale):
    parts = []
    for scene in SCENES:
        mine = sorted((r for r in rows if r["scene"] == scene), key=lambda r: r["blocks"])
        if not mine:
            continue
        lo, hi = mine[0], mine[-1]
        best = {t: max(r["runs"][str(t)]["contact_steps_per_s"] for r in mine) for t in THREADS}
        rate = [r["runs"]["1"]["block_steps_per_s"] for r in (lo, hi)]
        text = (f"{scene}: {lo['blocks']}-{hi['blocks']} blocks, {rate[0]:.3g}-{rate[1]:.3g} "
                f"block-steps/s (1 thread), up to {best[1]:.3g} contact-steps/s on 1 thread, "
                f"{best[2]:.3g} on 2")
        for key in (f"{scene}/1 paired", f"{scene}/1"):
            if key in scale:
                text += (f", cost per block-step x{scale[key]['ratio']:.2f} at the largest"
                         + (" (paired)" if "paired" in key else ""))
                break
        parts.append(text)
    return "throughput: " + "; ".join(parts)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=list(SIZES),
                        help="target block counts (default 1000 4000 16000 64000)")
    parser.add_argument("--quick", action="store_true", help="1000 blocks only (smoke test)")
    parser.add_argument("--budget", type=float, default=5.0,
                        help="seconds of stepping to aim at per measurement (default 5)")
    parser.add_argument("--out", type=Path, default=RESULTS, help="results folder")
    parser.add_argument("--worker", nargs=2, metavar=("SCENE", "SIZE"), help=argparse.SUPPRESS)
    parser.add_argument("--pair", type=int, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)

    if args.worker:
        scene, size = args.worker[0], int(args.worker[1])
        result = (measure(scene, size, args.budget) if args.pair is None
                  else measure_pair(scene, size, args.pair, args.budget))
        print("RESULT " + json.dumps(result), flush=True)
        return None

    import scenes

    sizes = [1000] if args.quick else sorted(args.sizes)
    rows = []
    for size in sizes:
        for scene in SCENES:
            row = run_one(scene, size, args.budget)
            r1, r2 = row["runs"]["1"], row["runs"]["2"]
            print(f"  {scene:4} {row['blocks']:6d} blocks {r1['contacts']:8.0f} contacts: "
                  f"setup {row['setup_s']:.2f} s (cut {row['generate_s']:.2f} s), "
                  f"first step {row['first_step_s']:.2f} s, "
                  f"{r1['step_s'] * 1e3:.2f} ms/step (1 thread) {r2['step_s'] * 1e3:.2f} "
                  f"(2 threads), {row['peak_rss_mb']:.0f} MB peak", file=sys.stderr, flush=True)
            rows.append(row)
    pairs = []
    if len(sizes) > 1:
        for scene in SCENES:
            pair = run_one(scene, sizes[0], args.budget, pair_with=sizes[-1])
            print(f"  {scene:4} paired {sizes[0]} / {sizes[-1]}: cost per block-step "
                  f"x{pair['ratio']:.2f}", file=sys.stderr, flush=True)
            pairs.append(pair)
    scale = scaling(rows, pairs)
    args.out.mkdir(parents=True, exist_ok=True)
    report = {"benchmark": "throughput", "date": time.strftime("%Y-%m-%d %H:%M"),
              "machine": scenes.machine(), "budget_s": args.budget, "rows": rows,
              "pairs": pairs, "scaling": scale}
    (args.out / "throughput.json").write_text(json.dumps(report, indent=1))
    plot(rows, args.out / "throughput.png")
    line = summary(rows, scale)
    print(line)
    return report


if __name__ == "__main__":
    main()
