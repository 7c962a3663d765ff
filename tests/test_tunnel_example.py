"""The tunnel example in its tiny mode: both scenarios give the verdict they are built
for, and every picture and VTU file lands in the output folder."""

import sys
from pathlib import Path

import meshio
import pytest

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
