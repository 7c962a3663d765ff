"""blockdem against pymunk (Chipmunk2D): the same brick wall, and a block on an incline.

pymunk is a rigid-body game engine: impulses on an iterative contact solver, stable at
any time step, no contact stiffness.  blockdem is a distinct element code: explicit
central differences over contact springs, exact Coulomb friction, a time step bounded
by the stiffness.  So the two are compared on what both do:

    wall     the staggered brick wall of throughput.py (1.0 m x 0.5 m bricks, fixed floor
             and walls, gravity, friction 0.6) at 1k, 4k and 16k bricks: contact-steps
             per second, 1 and 2 threads each (blockdem's measured in a fresh process
             by throughput.py; pymunk's Space(threaded=True) with threads = 1 or 2);
    incline  a 1 m block on a 20 deg joint, gravity tilted by 30 deg, for 1 s: error
             of x(1 s) against the closed form as the time step varies.

A contact is a contact point: pymunk's arbiters carry one or two, blockdem's edge-edge
contact is two corner-edge contacts, so the counts match for bricks lying flush.

pymunk is optional (pip install pymunk): without it, this script says so and measures
blockdem alone.

    python benchmarks/compare_pymunk.py            # 1k, 4k, 16k bricks
    python benchmarks/compare_pymunk.py --quick    # 1k only

Writes benchmarks/results/compare_pymunk.json and prints one summary line.  Times are
measured, never checked.
"""

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

import blockdem as bd
import scenes
import throughput

HERE = Path(__file__).resolve().parent
RESULTS = HERE / "results"
SIZES = (1000, 4000, 16000)
DENSITY = 2600.0                # kg/m^3, blockdem's default rock
PYMUNK_DT = 1.0 / 240.0         # s, a usual physics sub-step
PYMUNK_ITERATIONS = 10          # pymunk's default solver iterations
PYMUNK_SLOP = 1e-3              # m of allowed overlap (pymunk's default 0.1 is for pixels)
# time steps of the incline runs: pymunk in seconds; blockdem as fractions of its limit
# and as the same absolute steps as pymunk (refused where above the limit)
PYMUNK_STEPS = (1 / 30, 1 / 60, 1 / 120, 1 / 240, 1 / 1000, 1 / 4000, 1e-4)
BLOCKDEM_FRACTIONS = (0.1, 0.25, 0.5, 1.0)
BLOCKDEM_ABSOLUTE = (1 / 60, 1e-3, 1e-4)


def import_pymunk():
    try:
        import pymunk
    except ImportError:
        return None
    return pymunk


# ---------------------------------------------------------------- pymunk scenes
def pymunk_wall(pymunk, bricks, walls, threads):
    """The brick wall in a pymunk Space: static floor and walls, dynamic boxes."""
    space = pymunk.Space(threaded=threads > 1)
    if threads > 1:
        space.threads = threads
    space.gravity = (0.0, -scenes.G)
    space.iterations = PYMUNK_ITERATIONS
    space.collision_slop = PYMUNK_SLOP
    for x0, y0, x1, y1 in walls:
        shape = pymunk.Poly(space.static_body, [(x0, y0), (x1, y0), (x1, y1), (x0, y1)])
        shape.friction = 1.0        # pymunk multiplies the two shapes' coefficients
        space.add(shape)
    for x0, y0, x1, y1 in bricks:
        body = pymunk.Body()
        body.position = (0.5 * (x0 + x1), 0.5 * (y0 + y1))
        shape = pymunk.Poly.create_box(body, (x1 - x0, y1 - y0))
        shape.density = DENSITY
        shape.friction = math.sqrt(scenes.WALL_FRICTION)   # brick on brick: 0.6
        space.add(body, shape)
    return space


def contact_points(pymunk, space):
    """(contact points, arbiters) of the space now, read in bulk (pymunk.batch)."""
    import pymunk.batch

    data = pymunk.batch.Buffer()
    pymunk.batch.get_space_arbiters(space, pymunk.batch.ArbiterFields.CONTACT_COUNT, data)
    counts = np.frombuffer(data.int_buf(), dtype=np.uintp)    # uintptr_t per arbiter
    return int(counts.sum()), len(counts)


def pymunk_throughput(pymunk, size, budget):
    bricks, walls = scenes.wall_layout(size)
    out = {"bricks": len(bricks), "dt": PYMUNK_DT, "iterations": PYMUNK_ITERATIONS}
    for threads in (1, 2):
        t0 = time.perf_counter()
        space = pymunk_wall(pymunk, bricks, walls, threads)
        setup = time.perf_counter() - t0
        for _ in range(10):
            space.step(PYMUNK_DT)
        t0 = time.perf_counter()
        for _ in range(5):
            space.step(PYMUNK_DT)
        per_step = (time.perf_counter() - t0) / 5
        steps = int(min(20000, max(10, budget / per_step)))
        before = contact_points(pymunk, space)[0]
        load = scenes.load()
        t0 = time.perf_counter()
        for _ in range(steps):
            space.step(PYMUNK_DT)
        elapsed = time.perf_counter() - t0
        points, arbiters = contact_points(pymunk, space)
        contacts = 0.5 * (before + points)
        out[str(threads)] = {"threads": threads, "setup_s": setup, "steps": steps,
                             "seconds": elapsed, "load": load, "contacts": contacts,
                             "arbiters": arbiters, "step_s": elapsed / steps,
                             "contact_steps_per_s": contacts * steps / elapsed,
                             "block_steps_per_s": len(bricks) * steps / elapsed,
                             "simulated_s_per_s": PYMUNK_DT * steps / elapsed}
    return out


def pymunk_incline(pymunk, dt):
    """x(1 s) of the sliding block in pymunk with step dt; the block first settles on
    the base under the normal part of gravity and is then released from rest."""
    space = pymunk.Space()
    space.iterations = PYMUNK_ITERATIONS
    space.collision_slop = PYMUNK_SLOP
    base = pymunk.Poly(space.static_body, [(-2.0, -1.0), (40.0, -1.0), (40.0, 0.0), (-2.0, 0.0)])
    base.friction = 1.0
    body = pymunk.Body()
    body.position = (0.5, 0.5)
    block = pymunk.Poly.create_box(body, (1.0, 1.0))
    block.density = DENSITY
    block.friction = math.tan(math.radians(scenes.PHI))
    space.add(base, body, block)
    gx, gy = scenes.tilted_gravity()
    space.gravity = (0.0, gy)
    for _ in range(max(1, round(0.5 / dt))):
        space.step(dt)
    body.velocity = (0.0, 0.0)
    body.angular_velocity = 0.0
    start = body.position.x
    space.gravity = (gx, gy)
    steps = max(1, round(1.0 / dt))
    t0 = time.perf_counter()
    for _ in range(steps):
        space.step(1.0 / steps)
    wall = time.perf_counter() - t0
    exact = scenes.incline_exact(1.0)
    x = body.position.x - start
    return {"engine": "pymunk", "dt": 1.0 / steps, "steps": steps, "wall_s": wall, "x": x,
            "error": abs(x - exact) / exact, "status": "ok"}


# ---------------------------------------------------------------- blockdem
def blockdem_incline(fraction=None, dt=None):
    model, block = scenes.incline_model()
    model.progress = False
    start = model.position[block, 0]
    point = {"engine": "blockdem", "dt_limit": model.dt_limit, "dt_fraction": fraction}
    try:
        model.dt = fraction * model.dt_limit if fraction is not None else dt
    except bd.TimeStepError as e:
        return dict(point, dt=dt, status="refused", message=str(e))
    step0 = model.step
    t0 = time.perf_counter()
    model.run(time=1.0)
    wall = time.perf_counter() - t0
    exact = scenes.incline_exact(1.0)
    x = model.position[block, 0] - start
    return dict(point, dt=model.dt, steps=model.step - step0, wall_s=wall, x=x,
                error=abs(x - exact) / exact, status="ok")


# ---------------------------------------------------------------- driver
def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="1000 bricks only")
    parser.add_argument("--budget", type=float, default=5.0,
                        help="seconds of stepping to aim at per measurement (default 5)")
    parser.add_argument("--out", type=Path, default=RESULTS, help="results folder")
    args = parser.parse_args(argv)

    pymunk = import_pymunk()
    if pymunk is None:
        print("compare_pymunk: pymunk is not installed (pip install pymunk): measuring "
              "blockdem alone", file=sys.stderr)
    sizes = (1000,) if args.quick else SIZES
    wall = []
    for size in sizes:
        row = {"size": size, "blockdem": throughput.run_one("wall", size, args.budget)}
        for run in row["blockdem"]["runs"].values():
            run["simulated_s_per_s"] = row["blockdem"]["dt"] / run["step_s"]
        if pymunk is not None:
            row["pymunk"] = pymunk_throughput(pymunk, size, args.budget)
        wall.append(row)
        b = row["blockdem"]["runs"]
        text = (f"  wall {size}: blockdem {b['1']['contact_steps_per_s']:.3g} / "
                f"{b['2']['contact_steps_per_s']:.3g} contact-steps/s (1 / 2 threads), "
                f"{b['1']['simulated_s_per_s']:.3g} simulated s per s")
        if pymunk is not None:
            p = row["pymunk"]
            text += (f"; pymunk {p['1']['contact_steps_per_s']:.3g} / "
                     f"{p['2']['contact_steps_per_s']:.3g}, {p['1']['simulated_s_per_s']:.3g}")
        print(text, file=sys.stderr, flush=True)

    incline = [blockdem_incline(fraction=f) for f in BLOCKDEM_FRACTIONS]
    incline += [blockdem_incline(dt=dt) for dt in BLOCKDEM_ABSOLUTE]
    if pymunk is not None:
        incline += [pymunk_incline(pymunk, dt) for dt in PYMUNK_STEPS]
    for p in incline:
        text = f"  incline {p['engine']:8} dt {p['dt']:.3g} s: {p['status']}"
        if "error" in p:
            text += f", error {p['error']:.3g} in {p['wall_s']:.3g} s"
        print(text, file=sys.stderr)

    args.out.mkdir(parents=True, exist_ok=True)
    report = {"benchmark": "compare_pymunk", "date": time.strftime("%Y-%m-%d %H:%M"),
              "machine": scenes.machine(),
              "pymunk": None if pymunk is None else {
                  "version": pymunk.version, "chipmunk": pymunk.chipmunk_version,
                  "dt": PYMUNK_DT, "iterations": PYMUNK_ITERATIONS, "slop": PYMUNK_SLOP},
              "wall": wall, "incline": {"exact_m": scenes.incline_exact(1.0), "points": incline}}
    (args.out / "compare_pymunk.json").write_text(json.dumps(report, indent=1))
    print(summary(wall, incline, pymunk is not None))
    return report


def summary(wall, incline, with_pymunk):
    big = wall[-1]
    b = big["blockdem"]["runs"]["1"]
    text = (f"compare_pymunk: wall {big['size']} bricks, 1 thread: blockdem "
            f"{b['contact_steps_per_s']:.3g} contact-steps/s ({b['simulated_s_per_s']:.3g} "
            f"simulated s per s)")
    if with_pymunk:
        p = big["pymunk"]["1"]
        text += (f", pymunk {p['contact_steps_per_s']:.3g} ({p['simulated_s_per_s']:.3g} at "
                 f"dt {PYMUNK_DT:.3g} s)")
        worst = max(p_["error"] for p_ in incline if p_["engine"] == "pymunk")
        text += f"; incline error pymunk up to {worst:.2g}"
    else:
        text += " (pymunk not installed: skipped)"
    errors = [p["error"] for p in incline if p["engine"] == "blockdem" and "error" in p]
    refused = sum(p["status"] == "refused" for p in incline)
    text += f", blockdem {min(errors):.2g}-{max(errors):.2g} ({refused} time steps refused)"
    return text


if __name__ == "__main__":
    main()
