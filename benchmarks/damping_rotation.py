"""Local damping and the orientation of a scene: the same slope built two ways.

The README's slab (2 m x 1 m, cut by a vertical joint) on a 40 deg slope, friction 30
deg, stepped with local damping 0.8 (the damping `solve` uses), built two ways that
are one scene: upright (a horizontal base, gravity tilted by 40 deg) and turned (the
base on a 40 deg slope, gravity vertical).  With damping on the global x and y
components (Model.damping_mode = "global", UDEC's) the two slide differently; with
damping along the velocity ("velocity") they slide the same.  Undamped they agree
(tests/test_invariance.py).

    sliding  phi = 30 deg: along-slope displacement against time, each mode and frame,
             and the difference of the turned scene from the upright one;
    holding  phi = 45 deg: steps of solve(ratio=1e-5) to equilibrium and the
             displacement it ends at, each mode and frame.

    python benchmarks/damping_rotation.py          # a few seconds

Writes benchmarks/results/damping_rotation.json and docs/damping_rotation.png (the
sliding case) and prints one summary line.
"""

import json
import math
import sys
from pathlib import Path

import numpy as np

import blockdem as bd

HERE = Path(__file__).resolve().parent
RESULTS = HERE / "results"
FIGURE = HERE.parent / "docs" / "damping_rotation.png"
THETA = 40.0            # slope (deg)
ALPHA = 0.8             # local damping
STEPS, EVERY = 4000, 20
G = 9.81


def slab(turned, friction, mode):
    """The slab on its slope; turned: built on a 40 deg slope under vertical gravity,
    else on a horizontal base under gravity tilted by 40 deg.  Returns (model, ids of
    the two blocks, unit vector down the slope)."""
    t = math.radians(THETA)
    angle = -t if turned else 0.0            # turning the base by -40 deg makes the slope
    c, s = math.cos(angle), math.sin(angle)
    turn = np.array([[c, -s], [s, c]])
    model = bd.Model(gravity=turn @ (G * np.array([math.sin(t), -math.cos(t)])),
                     joint=bd.Coulomb(kn=1e10, ks=1e10, friction=friction))
    model.add_block(np.array([(-1, -1), (30, -1), (30, 0), (-1, 0)], float) @ turn.T,
                    fixed=True)
    pieces = bd.cut(bd.box(0, 0, 2, 1), [bd.JointSet(dip=90, spacing=1.0)])
    ids = model.add_blocks([np.asarray(p) @ turn.T for p in pieces])
    model.damping, model.damping_mode = ALPHA, mode
    return model, ids, turn @ np.array([1.0, 0.0])


def sliding():
    """Along-slope displacement (m, mean of the two blocks) every EVERY steps, for each
    mode and frame, with the time (s)."""
    out = {}
    for mode in ("global", "velocity"):
        for turned in (False, True):
            model, ids, down = slab(turned, 30.0, mode)
            xs = []
            for _ in range(STEPS // EVERY):
                model.cycle(EVERY)
                xs.append(float(np.mean(model.displacement[ids] @ down)))
            out[f"{mode}, {'turned' if turned else 'upright'}"] = xs
    out["time"] = [float(model.dt * EVERY * (k + 1)) for k in range(STEPS // EVERY)]
    return out


def holding():
    """solve() to ratio 1e-5 with friction 45 deg (the slab holds): steps and the
    largest displacement, each mode and frame."""
    out = {}
    for mode in ("global", "velocity"):
        for turned in (False, True):
            model, ids, _ = slab(turned, 45.0, mode)
            result = model.solve(ratio=1e-5, progress=False)
            out[f"{mode}, {'turned' if turned else 'upright'}"] = {
                "converged": bool(result.converged), "steps": int(result.steps),
                "max_displacement_m": float(result.max_displacement)}
    return out


def figure(slide, path):
    import matplotlib
    matplotlib.use("Agg")
    from matplotlib import pyplot

    t = np.array(slide["time"])
    a = G * (math.sin(math.radians(THETA)) - math.cos(math.radians(THETA))
             * math.tan(math.radians(30.0)))
    fig, (left, right) = pyplot.subplots(1, 2, figsize=(10.5, 4.0))
    styles = {"global, upright": ("C0", "-"), "global, turned": ("C1", "-"),
              "velocity, upright": ("C2", "-"), "velocity, turned": ("k", ":")}
    for name, (color, line) in styles.items():
        left.plot(t, slide[name], color=color, ls=line, label=name)
    left.plot(t, (1.0 - ALPHA) * a * t ** 2 / 2, color="0.6", ls="--",
              label=f"(1 - {ALPHA}) x undamped")
    left.set_xlabel("time (s)")
    left.set_ylabel("displacement down the slope (m)")
    left.set_title(f"slab on a {THETA:g}° slope, φ = 30°, local damping {ALPHA}")
    left.legend(fontsize=8)
    for mode, color in (("global", "C1"), ("velocity", "k")):
        diff = np.abs(np.array(slide[f"{mode}, turned"]) - np.array(slide[f"{mode}, upright"]))
        right.semilogy(t, np.maximum(diff, 1e-17), color=color, label=f"{mode} damping")
    right.set_xlabel("time (s)")
    right.set_ylabel("|turned - upright| (m), block 1 m")
    right.set_title("the same scene built turned by 40°")
    right.legend(fontsize=8)
    right.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    bd.save_figure(fig, path, dpi=110)


def main():
    slide = sliding()
    hold = holding()
    RESULTS.mkdir(exist_ok=True)
    (RESULTS / "damping_rotation.json").write_text(json.dumps(
        {"slope_deg": THETA, "damping": ALPHA, "steps": STEPS, "sliding": slide,
         "holding": hold}, indent=1))
    figure(slide, FIGURE)
    end = {name: xs[-1] for name, xs in slide.items() if name != "time"}
    print(f"after {slide['time'][-1]:.2f} s: global upright {end['global, upright']:.4f} m, "
          f"turned {end['global, turned']:.4f} m; velocity upright "
          f"{end['velocity, upright']:.4f} m, turned {end['velocity, turned']:.4f} m; "
          f"solve steps (phi 45): " + ", ".join(f"{k} {v['steps']}" for k, v in hold.items()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
