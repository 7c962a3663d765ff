"""Shared set-ups for the tests: small assemblies built in a few lines."""

import math

import numpy as np
import pytest

import blockdem as bd


def tilted_gravity(theta_deg, g=9.81):
    """Gravity of magnitude g tilted by theta: a horizontal base becomes an incline."""
    t = math.radians(theta_deg)
    return (g * math.sin(t), -g * math.cos(t))


def block_on_base(joint, gravity=(0.0, -9.81), width=1.0, height=1.0, base_length=40.0,
                  rock=None):
    """A free width x height block resting on a long fixed base whose top is y = 0."""
    model = bd.Model(gravity=gravity, joint=joint)
    base = model.add_block([(-2.0, -1.0), (base_length, -1.0), (base_length, 0.0), (-2.0, 0.0)],
                           rock=rock, fixed=True)
    block = model.add_block([(0.0, 0.0), (width, 0.0), (width, height), (0.0, height)], rock=rock)
    return model, base, block


def settle(model, ratio=1e-6):
    """Bring a block to rest on its base under the normal part of gravity alone, so a
    test starts from the static state its closed form assumes (no bounce)."""
    g = model.gravity.copy()
    model.gravity = np.array([0.0, g[1]])
    result = model.solve(ratio=ratio)
    assert result.converged, result
    model.gravity = g
    model.time = 0.0
    return model.displacement.copy()


def load_in_stages(model, gravity, stages=20):
    """Take gravity from its present value to `gravity` in stages that shrink towards
    the target, solving after each, so the dynamic overshoot of a stage (a fraction of
    its increment) stays far below the margins a test checks."""
    start = model.gravity.copy()
    change = np.asarray(gravity, dtype=float) - start
    for s in np.linspace(0.0, 1.0, stages + 1)[1:]:
        model.gravity = start + (1.0 - (1.0 - s) ** 2) * change
        model.solve(ratio=1e-5, max_steps=20_000)


def jointed_model(steps=50):
    """16 blocks of a 4 x 4 m jointed square on a fixed base, a disc dropped on top,
    recording the disc's height, after `steps` steps."""
    model = bd.Model(joint=bd.Coulomb(kn=1e9, ks=1e8, friction=30.0))
    model.add_block([(-1, -1), (5, -1), (5, 0), (-1, 0)], fixed=True)
    model.add_blocks(bd.cut(bd.box(0, 0, 4, 4), [bd.JointSet(dip=0, spacing=1),
                                                 bd.JointSet(dip=90, spacing=1)]))
    model.add_disc((2.0, 4.45), 0.4)
    model.history("disc y", lambda m: m.position[-1, 1], every=5)
    model.cycle(steps)
    return model


@pytest.fixture
def rng():
    return np.random.default_rng(12345)
