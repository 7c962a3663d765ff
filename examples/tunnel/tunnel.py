"""A horseshoe tunnel in jointed rock, excavated in two stages: is the roof stable?

The rock mass is cut by two joint sets; the tunnel (6 m wide, 6 m high) sits at depth
under gravity and a horizontal / vertical in situ stress.  The top heading is taken
out first, then the bench, each followed by a static solve.  Two scenarios:

    clamped   rough joints (55 deg) and a high horizontal stress: friction above the
              wedges' half apex angles (40 deg in the roof, 50 deg in the walls) lets
              the clamping hold them;
    keyblock  smoother joints: friction (30 deg) below the roof wedges' half apex angle
              (40 deg from vertical), so no clamping can hold them: the key block falls.

Both start from an in situ stress inside the joints' strength (k0 near 1: a rock mass
with k0 = 0.2 and 25 deg joints at these dips would be sliding before any excavation).

    python examples/tunnel/tunnel.py                 # small model, both scenarios
    python examples/tunnel/tunnel.py --size large --out out/tunnel

Writes PNG figures, VTU files (with a .pvd series per scenario, for ParaView) and a
stability report per stage into the output folder.
"""

import argparse
import time
from pathlib import Path

import numpy as np
import shapely

import blockdem as bd
from blockdem.io import VTUSeries

SIZES = {  # half width of the model (m), joint spacings (m)
    "tiny": (10.0, (2.0, 2.4)),      # for the test suite
    "small": (15.0, (2.0, 2.4)),
    "medium": (25.0, (1.5, 1.8)),
    "large": (40.0, (1.0, 1.2)),
}
SCENARIOS = {  # friction (deg), ratio of horizontal to vertical in situ stress
    "clamped": (55.0, 1.2),
    "keyblock": (30.0, 1.0),
}
DEPTH = 60.0         # depth of the tunnel axis below surface (m)
DENSITY = 2600.0     # kg/m3
WIDTH, HEIGHT, BENCH = 6.0, 6.0, 2.0   # tunnel width, height, bench height (m)
RELAX_STEPS = 2000   # steps over which an excavated stage's support fades out


def build(size, friction, k0):
    """Model of the rock mass around the tunnel, cut and stressed, not yet excavated."""
    half, (s1, s2) = SIZES[size]
    tunnel = bd.horseshoe((0.0, -HEIGHT / 2), WIDTH, HEIGHT)
    floor = -HEIGHT / 2
    heading = tunnel.intersection(bd.box(-WIDTH, floor + BENCH, WIDTH, floor + HEIGHT + 1))
    bench = tunnel.intersection(bd.box(-WIDTH, floor - 1, WIDTH, floor + BENCH))
    joints = [bd.JointSet(dip=50.0, spacing=s1, origin=(0.3, 0.7)),
              bd.JointSet(dip=130.0, spacing=s2, origin=(-0.2, 0.4))]
    blocks = bd.cut(bd.box(-half, -half, half, half), joints, outlines=[heading, bench])

    joint = bd.Coulomb(kn=2e10, ks=2e9, friction=friction)
    model = bd.Model(gravity=(0.0, -9.81), joint=joint)
    model.add_blocks(blocks, rock=bd.Rock(density=DENSITY))
    rho_g = DENSITY * 9.81
    # in situ stress at the tunnel axis y = 0 (compression negative), growing with depth
    sv = -rho_g * DEPTH
    model.insitu(k0 * sv, sv, 0.0, gradient=(k0 * rho_g, rho_g, 0.0), datum=0.0)
    # the overburden loads the top; sides and base sit on rollers, which also keep the
    # assembly from drifting as a whole
    model.boundary("traction", "top")
    for side in ("left", "right", "bottom"):
        model.boundary("roller", side)
    return model, heading, bench


def crown(model, heading):
    """Id of the block at the tunnel crown (the roof block above the heading's top)."""
    top = heading.bounds[3]
    live = np.flatnonzero(~model.removed)
    probe = shapely.Point(0.0, top + 0.05)
    for i in live:
        if shapely.Polygon(model.vertices(i)).contains(probe):
            return int(i)
    return int(live[np.argmin(np.hypot(*(model.position[live] - (0.0, top)).T))])


def run(size="small", scenario="clamped", out="out/tunnel", max_steps=30_000):
    """Build, excavate in two stages and report; returns a dict of the results."""
    friction, k0 = SCENARIOS[scenario]
    out = Path(out) / scenario
    out.mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()
    model, heading, bench = build(size, friction, k0)
    roof = crown(model, heading)
    model.history("roof settlement (m)", lambda m: -m.displacement[roof, 1], every=50)
    series = VTUSeries(out, name="tunnel")
    report = {"scenario": scenario, "size": size, "blocks": int(model.n_blocks), "stages": []}
    initial = model.solve(ratio=1e-5, max_steps=max_steps)
    series.write(model)
    stages = [initial]
    for name, shape in (("top heading", heading), ("bench", bench)):
        model.excavate(shape, relax=RELAX_STEPS)
        result = model.solve(ratio=1e-5, max_steps=max_steps)
        stages.append(result)
        series.write(model)
        report["stages"].append(_stage_line(name, result))
        ax = bd.plot(model, forces=True, displacement=True,
                     title=f"{scenario}: after {name} ({'stable' if result.stable else 'UNSTABLE'})")
        bd.save_figure(ax, out / f"{name.replace(' ', '_')}.png")
    bd.save_figure(bd.plot_history(stages), out / "ratio.png")
    bd.save_figure(bd.plot_history(model), out / "roof_history.png")
    report["seconds"] = time.perf_counter() - started
    report["steps"] = int(model.step)
    report["falling"] = [int(i) for i in stages[-1].falling]
    report["roof_settlement_m"] = float(-model.displacement[roof, 1])
    report["max_displacement_m"] = float(max(s.max_displacement for s in stages[1:]))
    report["stable"] = all(s.stable for s in stages[1:])
    report["removed"] = int(model.removed.sum())
    return report


def _stage_line(name, result):
    return {"stage": name, "converged": result.converged, "steps": result.steps,
            "max_displacement_m": result.max_displacement, "falling": len(result.falling),
            "moved": len(result.moved), "slipped": len(result.slipped),
            "opened": len(result.opened)}


def print_report(report):
    verdict = "STABLE" if report["stable"] else "UNSTABLE"
    print(f"== {report['scenario']} ({report['size']}, {report['blocks']} blocks): {verdict}")
    for s in report["stages"]:
        print(f"   {s['stage']:<12} {'converged' if s['converged'] else 'NOT converged'} in "
              f"{s['steps']} steps; max displacement {s['max_displacement_m']:.3g} m; "
              f"{s['falling']} falling, {s['moved']} moved, {s['slipped']} joints slipped, "
              f"{s['opened']} opened")
    print(f"   falling blocks: {report['falling'] or 'none'}; roof settlement "
          f"{report['roof_settlement_m']:.3g} m; {report['steps']} steps in "
          f"{report['seconds']:.1f} s")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--size", choices=sorted(SIZES), default="small",
                        help="model size (default small: well under a minute)")
    parser.add_argument("--scenario", choices=sorted(SCENARIOS) + ["both"], default="both")
    parser.add_argument("--out", default="out/tunnel", help="output folder (default out/tunnel)")
    parser.add_argument("--max-steps", type=int, default=30_000,
                        help="step cap of each static solve (default 30000)")
    args = parser.parse_args(argv)
    names = sorted(SCENARIOS) if args.scenario == "both" else [args.scenario]
    reports = [run(args.size, name, args.out, args.max_steps) for name in names]
    for report in reports:
        print_report(report)
    print(f"figures and VTU files in {Path(args.out).resolve()}")
    return reports


if __name__ == "__main__":
    main()
