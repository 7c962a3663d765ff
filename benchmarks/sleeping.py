"""Sleeping blocks on the tunnel example: speed-up and agreement with the awake model.

For each size and scenario, examples/tunnel/tunnel.py's run() is timed twice in this
process, with every block awake and with `Model.sleep = bd.Sleep()` (the default rule:
a block sleeps after 100 steps below 2.5e-6 of the mean applied force, a quarter of
the solves' target 1e-5).  Both runs are the same model, so the falling blocks
are compared by id; the roof settlement (crown block) by its relative difference.

    python benchmarks/sleeping.py                      # small and medium, both scenarios
    python benchmarks/sleeping.py --sizes small        # a quick look

Writes benchmarks/results/sleeping.json and prints one line per case.  Times depend on
the machine and on what else runs on it: the load average is kept with each figure.
"""

import argparse
import json
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "examples" / "tunnel"))
sys.path.insert(0, str(HERE))

import scenes  # noqa: E402
import tunnel  # noqa: E402

RESULTS = HERE / "results"


def compare(size, scenario, out):
    """Awake and sleeping runs of one case; returns a dict of both and the comparison."""
    runs = {}
    for sleep in (False, True):
        load = scenes.load()
        report = tunnel.run(size, scenario, Path(out) / f"sleep{int(sleep)}", sleep=sleep)
        report["load"] = load
        report.pop("falling_outlines", None)
        runs["sleeping" if sleep else "awake"] = report
    awake, sleepy = runs["awake"], runs["sleeping"]
    roof = awake["roof_settlement_m"]
    return {"size": size, "scenario": scenario, "blocks": awake["blocks"],
            "awake": awake, "sleeping": sleepy,
            "speed_up": awake["seconds"] / sleepy["seconds"],
            "step_ratio": sleepy["steps"] / awake["steps"],
            "roof_difference": abs(sleepy["roof_settlement_m"] - roof) / abs(roof),
            "same_falling": sorted(awake["falling"]) == sorted(sleepy["falling"])}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--sizes", nargs="+", default=["small", "medium"],
                        choices=sorted(tunnel.SIZES))
    parser.add_argument("--scenarios", nargs="+", default=sorted(tunnel.SCENARIOS),
                        choices=sorted(tunnel.SCENARIOS))
    args = parser.parse_args(argv)
    tunnel.run("tiny", "clamped", tempfile.mkdtemp(), sleep=True)   # compile first
    cases = []
    with tempfile.TemporaryDirectory() as out:
        for size in args.sizes:
            for scenario in args.scenarios:
                case = compare(size, scenario, out)
                cases.append(case)
                a, s = case["awake"], case["sleeping"]
                print(f"{size:>6} {scenario:<8} {case['blocks']:>5} blocks: awake {a['seconds']:6.1f} s "
                      f"{a['steps']:>6} steps, sleeping {s['seconds']:6.1f} s {s['steps']:>6} steps "
                      f"(x{case['speed_up']:.2f}); roof {a['roof_settlement_m']:.4g} m vs "
                      f"{s['roof_settlement_m']:.4g} m ({100 * case['roof_difference']:.2f} %); "
                      f"falling {a['falling']} vs {s['falling']}")
    RESULTS.mkdir(exist_ok=True)
    (RESULTS / "sleeping.json").write_text(json.dumps(
        {"machine": scenes.machine(), "cases": cases}, indent=1))
    print(f"wrote {RESULTS / 'sleeping.json'}")


if __name__ == "__main__":
    main()
