"""Graded block size: the tunnel example with fine joints only near the tunnel, against
the full model.

For each size and scenario of examples/tunnel/tunnel.py, `run()` is called on the full
model (joints at the size's spacings everywhere) and on graded ones: fine joints
`within` a region of interest `widths` tunnel widths across, the far field at 3 times
the spacing, its joints 3 times softer (the example's default, `equivalent`: the far
field deforms as the finely jointed mass would) or as stiff as the others
(`same joints`).  Recorded per run: blocks, steps (and whether each solve converged),
wall seconds (build, three solves, figures and VTU files: what a user waits for), roof
settlement, largest displacement, and the falling blocks.  Compared with the full
model: speed-up (wall time and time per step), roof settlement difference (%), and
whether the same blocks fall.  Block ids differ between the models, so falling blocks
are compared by place: the outlines (where each block was cut) of the full model's
falling blocks against the graded model's, by the area of their symmetric difference
and by whether each block's centroid lies in a falling block of the other model.
Where the crown block falls (keyblock, small), the roof settlement is how far it fell
before the solve stopped, not an equilibrium value: it is recorded and compared, but a
difference there says little about the graded model.

    python benchmarks/graded.py                     # small and medium, ~4 min (2 cores)
    python benchmarks/graded.py --sizes small       # about 2 minutes
    python benchmarks/graded.py --widths 3 4 --same-joints 3 5

Writes benchmarks/results/graded.json and prints a table and one summary line.  Wall
times are measured, never checked: on a shared machine they are noisy (the JSON keeps
the load average).
"""

import argparse
import json
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

import shapely

import scenes

HERE = Path(__file__).resolve().parent
RESULTS = HERE / "results"
sys.path.insert(0, str(HERE.parent / "examples" / "tunnel"))
import tunnel  # noqa: E402  (the example is a script folder, not a package)

ROOF_TOLERANCE = 0.02        # relative roof settlement difference that counts as agreeing
SAME_PLACE = 0.01            # symmetric difference / union of falling outlines: the same


def code_version():
    """The commit measured, and the files changed since (the solver moves on)."""
    def git(*args):
        try:
            return subprocess.run(["git", *args], cwd=HERE, capture_output=True, text=True,
                                  timeout=10).stdout.strip()
        except (OSError, subprocess.SubprocessError):
            return ""
    return {"commit": git("rev-parse", "HEAD"),
            "changed": git("status", "--short", "--untracked-files=no").splitlines()}


def one_run(size, scenario, out, widths=None, equivalent=True):
    """tunnel.run() of the full model (widths None) or a graded one; the report, with
    what this benchmark adds."""
    graded = False if widths is None else float(widths)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")     # solves at the step cap warn; it is recorded
        load = scenes.load()
        started = time.perf_counter()
        r = tunnel.run(size, scenario, out=out, graded=graded, equivalent=equivalent)
        wall = time.perf_counter() - started
    stage_steps = [s["steps"] for s in r["stages"]]
    outlines = [shapely.Polygon(v) for v in r["falling_outlines"]]
    roi = None if widths is None else tunnel.region_of_interest(size, widths)
    return {
        "size": size, "scenario": scenario,
        "model": "full" if widths is None else
                 f"graded {widths:g} widths{'' if equivalent else ', same joints'}",
        "widths": widths, "equivalent": bool(widths is not None and equivalent),
        "roi_bounds_m": None if roi is None else [round(v, 3) for v in roi.bounds],
        "roi_area_m2": None if roi is None else round(roi.area, 3),
        "blocks": r["blocks"], "steps": r["steps"],
        "initial_steps": r["steps"] - sum(stage_steps),
        "stage_steps": stage_steps, "converged": [s["converged"] for s in r["stages"]],
        "wall_s": wall, "s_per_step": wall / max(r["steps"], 1), "load": load,
        "roof_settlement_m": r["roof_settlement_m"],
        "max_displacement_m": r["max_displacement_m"],
        "stable": r["stable"], "falling": r["falling"],
        "falling_centroids_m": [[round(c, 3) for c in p.centroid.coords[0]] for p in outlines],
        "falling_area_m2": float(shapely.union_all(outlines).area) if outlines else 0.0,
        "falling_outlines": r["falling_outlines"],
    }


def same_place(a, b):
    """Do the falling blocks of runs `a` and `b` lie in the same place?  (bool, the
    symmetric difference of their outlines over their union, and its area, m^2)."""
    pa = [shapely.Polygon(v) for v in a["falling_outlines"]]
    pb = [shapely.Polygon(v) for v in b["falling_outlines"]]
    if not pa and not pb:
        return True, 0.0, 0.0
    ua, ub = shapely.union_all(pa), shapely.union_all(pb)
    mismatch = ua.symmetric_difference(ub).area / ua.union(ub).area

    def centroids_in(blocks, union):
        return all(union.contains(p.centroid) for p in blocks)

    same = mismatch < SAME_PLACE and centroids_in(pa, ub) and centroids_in(pb, ua)
    return bool(same), float(mismatch), float(ua.symmetric_difference(ub).area)


def compare(full, graded):
    same, mismatch, apart = same_place(full, graded)
    roof = (graded["roof_settlement_m"] - full["roof_settlement_m"]) / full["roof_settlement_m"]
    return {
        "size": full["size"], "scenario": full["scenario"], "model": graded["model"],
        "blocks": [full["blocks"], graded["blocks"]],
        "speed_up": full["wall_s"] / graded["wall_s"],
        "step_speed_up": full["s_per_step"] / graded["s_per_step"],
        "steps": [full["steps"], graded["steps"]],
        "roof_settlement_m": [full["roof_settlement_m"], graded["roof_settlement_m"]],
        "roof_difference_pct": 100.0 * roof,
        "roof_agrees": bool(abs(roof) <= ROOF_TOLERANCE),
        "max_displacement_m": [full["max_displacement_m"], graded["max_displacement_m"]],
        "falling": [len(full["falling"]), len(graded["falling"])],
        "falling_same": same, "falling_mismatch": mismatch, "falling_apart_m2": apart,
    }


def agreement(c):
    """One comparison in words."""
    falling = "same" if c["falling_same"] else f"DIFFERENT ({c['falling_apart_m2']:.3g} m2 apart)"
    roof = "ok" if c["roof_agrees"] else f"beyond {100 * ROOF_TOLERANCE:g} %"
    return (f"{c['speed_up']:.1f}x faster ({c['step_speed_up']:.1f}x a step), roof "
            f"{c['roof_difference_pct']:+.1f} % ({roof}), falling {falling}")


def table(runs, comparisons):
    """The measured table, one line a run."""
    by_run = {(c["size"], c["scenario"], c["model"]): c for c in comparisons}
    lines = [(f"{'size':<7}{'scenario':<9}{'model':<31}{'blocks':>7}{'steps':>7}{'s':>7}"
              f"{'roof (mm)':>10}{'falling':>8}  agreement with the full model")]
    for r in runs:
        c = by_run.get((r["size"], r["scenario"], r["model"]))
        steps = f"{r['steps']}" + ("" if all(r["converged"]) else "*")
        lines.append(f"{r['size']:<7}{r['scenario']:<9}{r['model']:<31}{r['blocks']:>7}"
                     f"{steps:>7}{r['wall_s']:>7.1f}{1e3 * r['roof_settlement_m']:>10.4f}"
                     f"{len(r['falling']):>8}  {'' if c is None else agreement(c)}")
    lines.append("(* a stage stopped at the step cap, 30000, not converged; "
                 "falling: number of falling blocks)")
    return "\n".join(lines)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--sizes", nargs="+", default=["small", "medium"],
                        choices=sorted(tunnel.SIZES), help="model sizes (default small medium)")
    parser.add_argument("--scenarios", nargs="+", default=sorted(tunnel.SCENARIOS),
                        choices=sorted(tunnel.SCENARIOS))
    parser.add_argument("--widths", nargs="+", type=float, default=[3.0, 4.0, 5.0, 6.0, 7.0],
                        help="region of interest sizes, tunnel widths (default 3 to 7)")
    parser.add_argument("--same-joints", nargs="*", type=float, default=[3.0],
                        metavar="WIDTHS", help="also these sizes with far-field joints as "
                        "stiff as the others (default 3)")
    parser.add_argument("--out", type=Path, default=RESULTS, help="results folder")
    args = parser.parse_args(argv)

    runs, comparisons = [], []
    variants = [(w, True) for w in args.widths] + [(w, False) for w in args.same_joints]
    with tempfile.TemporaryDirectory() as out:
        for size in args.sizes:
            for scenario in args.scenarios:
                full = one_run(size, scenario, out)
                runs.append(full)
                print(f"{size} {scenario} full: {full['blocks']} blocks, {full['wall_s']:.1f} s",
                      file=sys.stderr)
                for widths, equivalent in variants:
                    graded = one_run(size, scenario, out, widths, equivalent)
                    runs.append(graded)
                    comparisons.append(compare(full, graded))
                    c = comparisons[-1]
                    print(f"{size} {scenario} {graded['model']}: {graded['blocks']} blocks, "
                          f"{graded['wall_s']:.1f} s, roof {c['roof_difference_pct']:+.1f} %, "
                          f"falling {'same' if c['falling_same'] else 'different'}",
                          file=sys.stderr)

    args.out.mkdir(parents=True, exist_ok=True)
    report = {"benchmark": "graded", "date": time.strftime("%Y-%m-%d %H:%M"),
              "machine": scenes.machine(), "code": code_version(), "coarse": tunnel.COARSE,
              "default_widths": tunnel.ROI_WIDTHS, "roof_tolerance": ROOF_TOLERANCE,
              "same_place": SAME_PLACE, "runs": runs, "comparisons": comparisons}
    (args.out / "graded.json").write_text(json.dumps(report, indent=1))
    print(table(runs, comparisons))
    default = [c for c in comparisons if c["model"] == f"graded {tunnel.ROI_WIDTHS:g} widths"]
    print("graded: " + "; ".join(
        f"{c['size']} {c['scenario']} {c['speed_up']:.1f}x faster, roof "
        f"{c['roof_difference_pct']:+.1f} %, falling {'same' if c['falling_same'] else 'different'}"
        for c in default) + f" (default region {tunnel.ROI_WIDTHS:g} widths; "
        f"load {scenes.load()}, timings noisy on a shared machine)")
    return report


if __name__ == "__main__":
    main()
