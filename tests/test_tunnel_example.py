"""The tunnel example in its tiny mode: both scenarios give the verdict they are built
for, and every picture and VTU file lands in the output folder."""

import sys
from pathlib import Path

import meshio
import pytest
import shapely

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "examples" / "tunnel"))
import tunnel  # noqa: E402


@pytest.fixture(scope="module")
def reports(tmp_path_factory):
    out = tmp_path_factory.mktemp("tunnel")
    return out, {r["scenario"]: r for r in tunnel.main(["--size", "tiny", "--out", str(out)])}


def test_clamped_roof_stands(reports):
    _, r = reports
    clamped = r["clamped"]
    assert clamped["stable"] and not clamped["falling"]
    assert clamped["roof_settlement_m"] < 0.01


def test_smooth_joints_drop_the_key_block(reports):
    _, r = reports
    keyblock = r["keyblock"]
    assert not keyblock["stable"] and keyblock["falling"]
    assert keyblock["roof_settlement_m"] > 0.05        # the crown block is among them


def test_pictures_and_vtu_written(reports):
    out, r = reports
    for scenario in r:
        folder = out / scenario
        for name in ("top_heading.png", "bench.png", "ratio.png", "roof_history.png"):
            assert (folder / name).stat().st_size > 10_000
        files = sorted(folder.glob("tunnel_*.vtu"))
        assert len(files) == 3 and (folder / "tunnel.pvd").exists()
        mesh = meshio.read(files[-1])
        polygons = sum(len(c.data) for c in mesh.cells if c.type.startswith("polygon"))
        assert polygons == r[scenario]["blocks"] - r[scenario]["removed"]


@pytest.fixture(scope="module")
def graded(tmp_path_factory):
    """The tiny model graded: fine joints within a region of interest 3 tunnel widths
    across, the far field at 3 x the spacing (tunnel.COARSE)."""
    out = tmp_path_factory.mktemp("tunnel_graded")
    runs = tunnel.main(["--size", "tiny", "--graded", "3", "--out", str(out)])
    return {r["scenario"]: r for r in runs}


def _falling_mismatch(a, b):
    """Symmetric difference over union of the two runs' falling blocks' outlines (where
    they were cut): block ids differ between a graded and a full model, places do not."""
    ua = shapely.union_all([shapely.Polygon(v) for v in a["falling_outlines"]])
    ub = shapely.union_all([shapely.Polygon(v) for v in b["falling_outlines"]])
    union = ua.union(ub).area
    return ua.symmetric_difference(ub).area / union if union > 0 else 0.0


def test_graded_model_is_smaller_and_agrees(reports, graded):
    _, full = reports
    for scenario, f in full.items():
        g = graded[scenario]
        mismatch = _falling_mismatch(f, g)
        roof = g["roof_settlement_m"] / f["roof_settlement_m"] - 1
        print(f"{scenario}: {g['blocks']} blocks graded, {f['blocks']} full; roof settlement "
              f"{g['roof_settlement_m']:.4g} m against {f['roof_settlement_m']:.4g} m "
              f"({100 * roof:+.2f} %); falling {len(g['falling'])} and {len(f['falling'])}, "
              f"places differ by {mismatch:.1e} of their area (bound 1e-2)")
        assert g["graded"] == 3.0 and g["blocks"] < f["blocks"]
        assert g["stable"] == f["stable"] and len(g["falling"]) == len(f["falling"])
        assert mismatch < 1e-2
    # the clamped roof stands in equilibrium: its settlement agrees within 2 %; the key
    # block falls in both (its displacement when the solve stops is not an equilibrium
    # value, so only that it fell is compared)
    assert abs(graded["clamped"]["roof_settlement_m"] / full["clamped"]["roof_settlement_m"]
               - 1) < 0.02
    assert graded["keyblock"]["roof_settlement_m"] > 0.05
