"""Figures: every option draws and returns an Axes, one polygon per live block, force
widths in proportion to fn, joint markers that match the contact flags, histories."""

import os
import stat
import warnings

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402
from matplotlib import pyplot  # noqa: E402
from matplotlib.axes import Axes  # noqa: E402
from matplotlib.collections import LineCollection, PathCollection, PolyCollection  # noqa: E402

import blockdem as bd  # noqa: E402
from blockdem.plot import (DISC_SIDES, MAX_FORCE_WIDTH, plot, plot_history,  # noqa: E402
                           save_figure)

from .conftest import block_on_base, jointed_model, tilted_gravity  # noqa: E402


@pytest.fixture(scope="module")
def model():
    return jointed_model()


@pytest.fixture(autouse=True)
def close_figures():
    yield
    pyplot.close("all")


def collection(ax, label, kind=PolyCollection):
    found = [c for c in ax.collections if isinstance(c, kind) and c.get_label() == label]
    assert len(found) == 1, f"expected one {kind.__name__} labelled {label!r}"
    return found[0]


@pytest.mark.parametrize("color", ["displacement", "velocity", "stress", "s1", "s2", None])
def test_every_option_draws_one_polygon_per_live_block(model, color):
    ax = plot(model, color=color, forces=True, displacement=True, joints=True, title="t")
    assert isinstance(ax, Axes)
    blocks = collection(ax, "blocks")
    assert len(blocks.get_paths()) == int((~model.removed).sum()) == 18
    assert ax.get_aspect() == 1.0
    assert ax.get_xlabel() == "x (m)" and ax.get_ylabel() == "y (m)"
    colour_bars = [a for a in ax.figure.axes if a is not ax]
    assert len(colour_bars) == (0 if color is None else 1)


def test_colour_bar_in_engineering_units(model):
    ax = plot(model, color="stress")
    bar = [a for a in ax.figure.axes if a is not ax][0]
    assert bar.get_ylabel() == "mean stress, tension + (kPa)"     # tens of kPa of self weight
    blocks = collection(ax, "blocks")
    stress = model.stress
    mean = 0.5 * (stress[:, 0] + stress[:, 1])
    free = ~model.fixed
    np.testing.assert_allclose(blocks.get_array()[free[~model.removed]], mean[free] / 1e3)
    assert blocks.get_array().mask[0]                                 # fixed base: grey


def test_fixed_blocks_hatched_and_disc_round(model):
    ax = plot(model, color=None, joints=False)
    hatched = collection(ax, "fixed")
    assert hatched.get_hatch() == "///" and len(hatched.get_paths()) == 1
    disc = collection(ax, "blocks").get_paths()[-1].vertices[:DISC_SIDES]
    radius = np.hypot(*(disc - model.position[-1]).T)
    np.testing.assert_allclose(radius, 0.4, rtol=1e-12)


def test_force_widths_proportional_to_normal_force(model):
    ax = plot(model, forces=True, joints=False)
    lines = collection(ax, "forces", LineCollection)
    fn = model.contacts.fn
    squeezed = fn[fn > 0]                          # compression only
    widths = np.asarray(lines.get_linewidths())
    assert len(widths) == len(squeezed) == len(lines.get_segments()) > 4
    top = int(np.argmax(squeezed))
    assert widths[top] == pytest.approx(MAX_FORCE_WIDTH, abs=1e-9)
    other = int(np.argmin(squeezed))
    ratio = widths[other] / widths[top]
    print(f"force width ratio {ratio:.6g}, fn ratio {squeezed[other] / squeezed[top]:.6g}")
    assert abs(ratio - squeezed[other] / squeezed[top]) < 1e-9
    np.testing.assert_allclose(widths, MAX_FORCE_WIDTH * squeezed / squeezed.max(), rtol=1e-12)


def test_displacement_arrows_auto_scaled_and_labelled(model):
    ax = plot(model, displacement=True, joints=False)
    arrows = [c for c in ax.collections if c.get_label() == "displacement"]
    assert len(arrows) == 1
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert any(t.startswith("displacement x ") and "largest" in t for t in labels), labels
    ax = plot(model, displacement=True, joints=False, scale=100.0)
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert any(t.startswith("displacement x 100 ") for t in labels), labels


def test_slipped_and_opened_joints_marked():
    model, _, _ = block_on_base(bd.Coulomb(kn=1e9, ks=1e9, friction=20.0),
                                gravity=tilted_gravity(40.0))
    model.cycle(300)                             # 40 degree incline, 20 degree friction
    c = model.contacts
    ax = plot(model, joints=True)
    slipped = collection(ax, "slipped", PathCollection)
    opened = collection(ax, "opened", PathCollection)
    assert c.has(bd.ContactState.SLIPPED).sum() > 0
    np.testing.assert_array_equal(slipped.get_offsets(), c.point[c.has(bd.ContactState.SLIPPED)])
    np.testing.assert_array_equal(opened.get_offsets(), c.point[c.has(bd.ContactState.OPENED)])
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert f"slipped ({c.has(bd.ContactState.SLIPPED).sum()})" in labels


def test_excavated_blocks_not_drawn():
    model = jointed_model()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)   # settled blocks straddle by 1e-5 m
        gone = model.excavate(bd.box(1, 1, 3, 3))
    assert len(gone) == 4
    ax = plot(model, forces=True, displacement=True)
    assert len(collection(ax, "blocks").get_paths()) == 18 - 4


def test_plot_into_given_axes_and_custom_values(model):
    fig, (left, right) = pyplot.subplots(1, 2)
    assert plot(model, ax=right, color=np.arange(model.n_blocks, dtype=float)) is right
    assert len(collection(right, "blocks").get_paths()) == 18 and not left.collections
    with pytest.raises(bd.BlockdemError, match="color='stres'"):
        plot(model, color="stres")
    with pytest.raises(bd.BlockdemError, match="one value per block"):
        plot(model, color=np.zeros(3))


def test_save_figure_writes_png_and_creates_folders(model, tmp_path):
    ax = plot(model, forces=True, displacement=True)
    path = save_figure(ax, tmp_path / "a" / "b" / "blocks.png")
    assert path.exists() and path.stat().st_size > 10_000
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert save_figure(ax.figure, tmp_path / "fig", dpi=50).name == "fig.png"
    assert not list(tmp_path.glob("a/b/.*"))        # no temporary file left behind


def test_plot_history_of_model_result_and_array(model):
    ax = plot_history(model)
    line = ax.get_lines()[0]
    record = model.histories["disc y"]
    np.testing.assert_array_equal(line.get_xdata(), record.time)
    np.testing.assert_array_equal(line.get_ydata(), record.value)
    assert ax.get_xlabel() == "time (s)"
    with pytest.raises(bd.BlockdemError, match="no history named 'nope'"):
        plot_history(model, names="nope")

    ratio = np.logspace(0, -5, 40)
    ax = plot_history(ratio)
    assert ax.get_yscale() == "log" and len(ax.get_lines()[0].get_xdata()) == 40
    result = bd.SolveResult(converged=True, steps=40, ratio=1e-5, target=1e-4,
                            ratio_history=ratio)
    ax = plot_history([result, result])
    assert ax.get_yscale() == "log"
    second = [line for line in ax.get_lines() if line.get_label() == "stage 2"][0]
    np.testing.assert_array_equal(second.get_xdata(), np.arange(41, 81))


@pytest.mark.parametrize("umask", [0o022, 0o077])
def test_saved_figure_gets_the_mode_of_the_umask(model, tmp_path, umask):
    """A PNG is as readable as any file the user writes: 0666 less the umask."""
    ax = plot(model)
    old = os.umask(umask)
    try:
        path = save_figure(ax, tmp_path / "blocks.png")
    finally:
        os.umask(old)
    assert stat.S_IMODE(path.stat().st_mode) == 0o666 & ~umask
