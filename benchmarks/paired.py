"""Throughput of two source trees of blockdem, old and new, in paired alternating windows.

The rule of a refactor: throughput stays within 5 %, as the median of at least 5 paired,
alternating windows of the old and new code.  Figures measured minutes apart move with
the machine's neighbours by 10 to 30 %; windows of both codes taken in turn see the same
state of the machine, so their ratio holds where the figures themselves do not.

Each tree runs in its own long-lived worker process that imports blockdem from that
tree (PYTHONPATH; numba's cache is the tree's own __pycache__, so a tree stepped before
starts warm) and builds the same scene with this folder's scenes.py (public API only).
Both build each (scene, size) once; per thread count both warm up, then step in turn,
the same number of steps per window, so that both models stay at the same step:

    old, new, old, new, ..., new, old          (--windows new windows, one more old)

Each new window lies between two old ones: its ratio is its contact-steps/s over the
mean of its two neighbours', which cancels a steady drift of the machine.  The figure
is the median of these ratios, and the spread their range; the same is given per
second of the worker's CPU time (all its threads), which neighbours that take a core
away in the middle of a window move less.  Only Model.cycle, Model.contacts,
Model.threads, Model.progress and Model.n_blocks are used: the models' internals
differ between the trees compared.

    python benchmarks/paired.py --old-rev main                      # this tree against main
    python benchmarks/paired.py --old /path/to/tree --new /path/to/other
    python benchmarks/paired.py --old-rev HEAD~3 --scenes rock --sizes 4000 --window 0.5

--old-rev checks the revision out into a temporary `git worktree` of this repository
(removed at the end unless --keep-tree; its numba cache starts cold, so the first build
compiles the kernels, a minute or two).  Writes benchmarks/results/paired.json and
prints one summary line.
"""

import argparse
import gc
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from machine import load

HERE = Path(__file__).resolve().parent
RESULTS = HERE / "results"
SCENES = ("rock", "wall")
SIZES = (4000, 16000)
THREADS = (1, 2)
WINDOWS = 5              # new windows per configuration (the old code gets one more)
WINDOW_S = 1.0           # seconds of stepping per window
WARMUP_STEPS = 10        # per thread count, before its windows
PROBE_STEPS = 5          # timed on the old code to choose the steps of a window
MIN_STEPS, MAX_STEPS = 5, 5000
TOLERANCE = 0.05         # the refactor's rule: new/old at least 1 - TOLERANCE
PREFIX = "PAIRED "       # marks the worker's replies on stdout (blockdem may print too)


# ---------------------------------------------------------------- worker
def worker():
    """Serve requests, one JSON line each on stdin, reply with one PREFIX line each."""
    import blockdem
    import numba

    import scenes

    state = {"model": None}

    def reply(obj):
        sys.stdout.write(PREFIX + json.dumps(obj) + "\n")
        sys.stdout.flush()

    reply({"blockdem": str(Path(blockdem.__file__).resolve().parent),
           "version": getattr(blockdem, "__version__", None), "numba": numba.__version__,
           "numba_threads": numba.config.NUMBA_NUM_THREADS, "machine": scenes.machine()})
    for line in sys.stdin:
        req = json.loads(line)
        op = req["op"]
        if op == "build":
            state["model"] = None
            t0 = time.perf_counter()
            if req["scene"] == "rock":
                model = scenes.rock_model(scenes.rock_polygons(req["size"]))
            else:
                model = scenes.wall_model(*scenes.wall_layout(req["size"]))
            model.progress = False
            built = time.perf_counter()
            model.threads = 1
            model.cycle(1)
            state["model"] = model
            reply({"blocks": int(model.n_blocks), "contacts": len(model.contacts),
                   "setup_s": built - t0, "first_step_s": time.perf_counter() - built})
        elif op == "cycle":                   # one timed window (or a warm-up)
            model = state["model"]
            model.threads = req["threads"]
            before = len(model.contacts)
            gc.collect()
            c0, t0 = time.process_time(), time.perf_counter()
            model.cycle(req["steps"])
            seconds, cpu = time.perf_counter() - t0, time.process_time() - c0
            reply({"seconds": seconds, "cpu_seconds": cpu,
                   "contacts": 0.5 * (before + len(model.contacts))})
        elif op == "drop":
            state["model"] = None
            reply({})
        elif op == "quit":
            reply({})
            return


class Worker:
    """A worker process stepping the blockdem of one source tree."""

    def __init__(self, name, tree, threads):
        self.name, self.tree = name, Path(tree).resolve()
        if not (self.tree / "blockdem" / "__init__.py").is_file():
            raise SystemExit(f"{name}: {self.tree} holds no blockdem/__init__.py")
        env = dict(os.environ)
        env["PYTHONPATH"] = os.pathsep.join(
            [str(self.tree)] + [p for p in [os.environ.get("PYTHONPATH")] if p])
        env["NUMBA_NUM_THREADS"] = str(threads)
        env.setdefault("OMP_WAIT_POLICY", "PASSIVE")   # an idle worker's threads sleep
        self.proc = subprocess.Popen(
            [sys.executable, str(Path(__file__).resolve()), "--worker"], env=env,
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, bufsize=1)
        self.info = self._read()
        if Path(self.info["blockdem"]) != self.tree / "blockdem":
            self.close()
            raise SystemExit(f"{name}: imported blockdem from {self.info['blockdem']}, "
                             f"not from {self.tree}")

    def _read(self):
        for line in self.proc.stdout:
            if line.startswith(PREFIX):
                return json.loads(line[len(PREFIX):])
            sys.stderr.write(f"[{self.name}] {line}")     # whatever blockdem printed
        raise RuntimeError(f"{self.name} worker ended (exit {self.proc.wait()})")

    def ask(self, **req):
        self.proc.stdin.write(json.dumps(req) + "\n")
        self.proc.stdin.flush()
        return self._read()

    def close(self):
        if self.proc.poll() is None:
            try:
                self.ask(op="quit")
            except (RuntimeError, OSError):
                pass
            self.proc.wait(timeout=30)


# ---------------------------------------------------------------- trees
def git(*args, cwd):
    return subprocess.run(["git", *args], cwd=cwd, capture_output=True, text=True,
                          check=True).stdout.strip()


def describe(tree):
    """Commit and state of a source tree, for the record."""
    try:
        rev = git("rev-parse", "HEAD", cwd=tree)
        dirty = bool(git("status", "--porcelain", "--", "blockdem", cwd=tree))
        subject = git("log", "-1", "--format=%s", cwd=tree)[:100]
    except (subprocess.CalledProcessError, OSError):
        rev, dirty, subject = None, None, None
    return {"path": str(Path(tree).resolve()), "commit": rev, "blockdem_modified": dirty,
            "subject": subject}


def checkout(rev, keep):
    """A `git worktree` of this repository at `rev`, in a temporary folder."""
    repo = git("rev-parse", "--show-toplevel", cwd=HERE)
    commit = git("rev-parse", "--verify", f"{rev}^{{commit}}", cwd=repo)
    path = Path(tempfile.mkdtemp(prefix=f"blockdem-{commit[:10]}-"))
    git("worktree", "add", "--detach", str(path), commit, cwd=repo)
    print(f"old: {rev} ({commit[:10]}) checked out in {path}"
          + ("" if keep else " (removed at the end)") + "; its numba cache starts cold",
          file=sys.stderr, flush=True)
    return repo, path


# ---------------------------------------------------------------- measurement
def measure(workers, scene, size, threads, window_s, windows):
    """Both workers build (scene, size); per thread count, warm up and step in
    alternating windows.  Returns one row per thread count."""
    old, new = workers
    built = {w.name: w.ask(op="build", scene=scene, size=size) for w in workers}
    rows = []
    for t in threads:
        for w in workers:
            w.ask(op="cycle", threads=t, steps=WARMUP_STEPS)
        probe = old.ask(op="cycle", threads=t, steps=PROBE_STEPS)
        steps = int(min(MAX_STEPS, max(MIN_STEPS, window_s * PROBE_STEPS / probe["seconds"])))
        # the new code takes the probe's steps too, so both stay at the same step
        new.ask(op="cycle", threads=t, steps=PROBE_STEPS)
        load_before = load()
        wall, cpu = {"old": [], "new": []}, {"old": [], "new": []}
        for k in range(2 * windows + 1):
            w = old if k % 2 == 0 else new
            r = w.ask(op="cycle", threads=t, steps=steps)
            wall[w.name].append(r["contacts"] * steps / r["seconds"])
            cpu[w.name].append(r["contacts"] * steps / r["cpu_seconds"])
        row = {"scene": scene, "size": size, "blocks": built["old"]["blocks"],
               "blocks_new": built["new"]["blocks"], "threads": t, "steps_per_window": steps,
               "setup_s": {k: v["setup_s"] for k, v in built.items()},
               "first_step_s": {k: v["first_step_s"] for k, v in built.items()},
               "load": [load_before, load()],
               # the rule's figure: contact-steps per second of wall-clock time
               "wall": compare(wall, windows),
               # per second of the process's CPU time (all its threads): what the code
               # costs, less moved by neighbours that take the cores away between windows
               "cpu": compare(cpu, windows)}
        rows.append(row)
        a, b = row["wall"], row["cpu"]
        print(f"  {scene:4} {row['blocks']:6d} blocks {t} thread{'s' if t > 1 else ' '}: "
              f"old {a['median']['old']:.3g} new {a['median']['new']:.3g} contact-steps/s, "
              f"new/old x{a['ratio']:.3f} ({a['spread'][0]:.3f}-{a['spread'][1]:.3f}); "
              f"per CPU second x{b['ratio']:.3f} ({b['spread'][0]:.3f}-{b['spread'][1]:.3f}); "
              f"{steps} steps a window, load {row['load'][1]}", file=sys.stderr, flush=True)
    for w in workers:
        w.ask(op="drop")
    return rows


def compare(rate, windows):
    """Medians of each code's windows, and new/old: each new window k over the mean of
    the old windows k and k + 1 on either side of it; the median of those is the ratio,
    their range the spread."""
    o, n = rate["old"], rate["new"]
    ratios = [n[k] / (0.5 * (o[k] + o[k + 1])) for k in range(windows)]
    return {"contact_steps_per_s": rate,
            "median": {"old": statistics.median(o), "new": statistics.median(n)},
            "window_ratios": ratios, "ratio": statistics.median(ratios),
            "spread": [min(ratios), max(ratios)],
            "ratio_of_medians": statistics.median(n) / statistics.median(o),
            "best_ratio": max(n) / max(o),               # fastest window of each
            "old_range": max(o) / min(o) - 1.0}          # the old code against itself


def summary(rows):
    parts = [f"{r['scene']} {r['blocks']} {r['threads']}t x{r['wall']['ratio']:.2f} "
             f"({r['wall']['spread'][0]:.2f}-{r['wall']['spread'][1]:.2f}, "
             f"CPU x{r['cpu']['ratio']:.2f})" for r in rows]
    worst = min(r["wall"]["ratio"] for r in rows)
    verdict = "within" if worst >= 1.0 - TOLERANCE else "NOT within"
    noisy = [r for r in rows if r["wall"]["spread"][1] - r["wall"]["spread"][0] > 2 * TOLERANCE]
    return (f"paired: new/old contact-steps/s, median of {len(rows[0]['wall']['window_ratios'])} "
            f"bracketed windows (range; per CPU second): " + "; ".join(parts)
            + f"; worst x{worst:.3f}: {verdict} {TOLERANCE:.0%}"
            + (f" ({len(noisy)} of {len(rows)} with window ratios spread over more than "
               f"{2 * TOLERANCE:.0%}: the machine is busy, more --windows help)" if noisy else ""))


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    which = parser.add_mutually_exclusive_group()
    which.add_argument("--old", type=Path, help="source tree of the old code")
    which.add_argument("--old-rev", help="git revision of this repository for the old code, "
                                         "checked out into a temporary worktree")
    parser.add_argument("--new", type=Path, default=HERE.parent,
                        help="source tree of the new code (default: this one)")
    parser.add_argument("--keep-tree", action="store_true",
                        help="keep the worktree of --old-rev (pass it as --old next time: "
                             "its numba cache is warm then)")
    parser.add_argument("--scenes", nargs="+", choices=SCENES, default=list(SCENES),
                        help="scenes of benchmarks/scenes.py (default rock wall)")
    parser.add_argument("--sizes", type=int, nargs="+", default=list(SIZES),
                        help="target block counts (default 4000 16000)")
    parser.add_argument("--threads", type=int, nargs="+", default=list(THREADS),
                        help="thread counts (default 1 2)")
    parser.add_argument("--windows", type=int, default=WINDOWS,
                        help=f"new windows per configuration, at least 5 (default {WINDOWS})")
    parser.add_argument("--window", type=float, default=WINDOW_S,
                        help=f"seconds of stepping per window (default {WINDOW_S})")
    parser.add_argument("--out", type=Path, default=RESULTS / "paired.json", help="JSON file")
    parser.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)

    if args.worker:
        return worker()
    if args.old is None and args.old_rev is None:
        parser.error("give --old TREE or --old-rev REV")
    if args.windows < 5:
        parser.error("--windows: at least 5 (the rule's median of 5 paired windows)")

    repo = worktree = None
    if args.old_rev is not None:
        repo, worktree = checkout(args.old_rev, args.keep_tree)
    old_tree = worktree or args.old
    trees = {"old": dict(describe(old_tree), rev=args.old_rev), "new": describe(args.new)}
    started = time.perf_counter()
    workers = []
    try:
        workers = [Worker("old", old_tree, max(args.threads)),
                   Worker("new", args.new, max(args.threads))]
        rows = []
        for scene in args.scenes:
            for size in sorted(args.sizes):
                rows += measure(workers, scene, size, args.threads, args.window, args.windows)
    finally:
        for w in workers:
            w.close()
        if worktree is not None and not args.keep_tree:
            subprocess.run(["git", "worktree", "remove", "--force", str(worktree)], cwd=repo,
                           capture_output=True)
    report = {
        "benchmark": "paired", "date": time.strftime("%Y-%m-%d %H:%M"),
        "machine": workers[1].info["machine"], "command": " ".join(sys.argv),
        "old": dict(trees["old"], **workers[0].info), "new": dict(trees["new"], **workers[1].info),
        "window_s": args.window, "windows": args.windows, "warmup_steps": WARMUP_STEPS,
        "tolerance": TOLERANCE, "wall_s": time.perf_counter() - started, "rows": rows,
    }
    line = summary(rows)
    report["summary"] = line
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(report, indent=1))
    print(line)
    return report


if __name__ == "__main__":
    main()
