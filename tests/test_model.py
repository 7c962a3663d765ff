"""Model: building, bad input that leaves the model unchanged, solve reporting, and a
determinism hash of the state after a fixed number of steps."""

import hashlib
import warnings

import numpy as np
import pytest

import blockdem as bd

UNIT = [(0, 0), (1, 0), (1, 1), (0, 1)]


def test_add_block_refuses_overlap_and_names_both():
    model = bd.Model()
    first = model.add_block(UNIT)
    with pytest.raises(bd.OverlapError, match=rf"block 1 overlaps block {first}"):
        model.add_block([(0.5, 0.5), (1.5, 0.5), (1.5, 1.5), (0.5, 1.5)])
    assert model.n_blocks == 1
    model.add_block([(1, 0), (2, 0), (2, 1), (1, 1)])     # sharing an edge is fine
    assert model.n_blocks == 2


def test_add_blocks_is_all_or_nothing():
    model = bd.Model()
    with pytest.raises(bd.OverlapError, match="block 2 overlaps block 0"):
        model.add_blocks([UNIT, [(3, 0), (4, 0), (4, 1), (3, 1)], [(0.2, 0.2), (0.8, 0.2), (0.5, 0.9)]])
    with pytest.raises(bd.GeometryError, match="block 1: self-intersecting"):
        model.add_blocks([UNIT, [(5, 0), (6, 1), (6, 0), (5, 1)]])
    assert model.n_blocks == 0


def test_clockwise_block_accepted_with_same_mass():
    model = bd.Model()
    a = model.add_block(UNIT[::-1], rock=bd.Rock(density=1000.0))
    assert model.mass[a] == pytest.approx(1000.0)
    assert model.inertia[a] == pytest.approx(1000.0 / 6.0)


def test_ids_and_masks_are_checked():
    model = bd.Model()
    model.add_block(UNIT)
    with pytest.raises(bd.BlockdemError, match="no block with id 5"):
        model.fix([5])
    with pytest.raises(bd.BlockdemError, match="mask has shape"):
        model.fix(np.array([True, False]))
    model.fix(np.array([True]))
    assert model.fixed[0]


@pytest.mark.parametrize("kwargs, word", [
    (dict(gravity=(0.0, float("nan"))), "gravity"), (dict(rounding=-1.0), "rounding"),
    (dict(joint="stiff"), "joint"),
])
def test_bad_model_arguments(kwargs, word):
    with pytest.raises(bd.BlockdemError, match=word):
        bd.Model(**kwargs)


def test_bad_disc_and_run_arguments():
    model = bd.Model()
    with pytest.raises(bd.GeometryError, match="radius"):
        model.add_disc((0, 0), -1.0)
    model.add_block(UNIT)
    with pytest.raises(bd.TimeStepError, match="time"):
        model.run(time=0.0)
    with pytest.raises(bd.BlockdemError, match="damping"):
        model.run(time=0.1, damping=1.5)
    assert model.step == 0


def test_solve_reports_step_cap():
    """A block on a steep frictionless slope never reaches equilibrium."""
    model = bd.Model(gravity=(5.0, -9.81), joint=bd.Coulomb(friction=0.0))
    model.add_block([(-1, -1), (50, -1), (50, 0), (-1, 0)], fixed=True)
    model.add_block(UNIT)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        result = model.solve(ratio=1e-5, max_steps=300)
    assert not result.converged and result.steps == 300
    assert any("NOT converged" in str(w.message) for w in caught)


def test_solve_converges_for_a_stack():
    model = bd.Model(joint=bd.Coulomb(friction=30.0))
    model.add_block([(-2, -1), (3, -1), (3, 0), (-2, 0)], fixed=True)
    ids = [model.add_block(np.array(UNIT) + (0.1 * k, k)) for k in range(3)]
    result = model.solve(ratio=1e-5)
    print(result)
    assert result.converged
    weight = model.mass[ids].sum() * 9.81
    base_load = model.contacts.fn[(model.contacts.b == 0) | (model.contacts.a == 0)].sum()
    assert abs(base_load - weight) / weight < 1e-3     # the base carries the whole stack


def _wall(seed_shift=0.0):
    model = bd.Model(joint=bd.Coulomb(friction=35.0))
    model.add_block([(-1, -1), (9, -1), (9, 0), (-1, 0)], fixed=True)
    for row in range(4):
        for col in range(4):
            x = col * 1.0 + 0.5 * (row % 2) + seed_shift
            model.add_block([(x, row * 0.5), (x + 1, row * 0.5), (x + 1, row * 0.5 + 0.5),
                             (x, row * 0.5 + 0.5)])
    return model


def _state_hash(model):
    h = hashlib.sha256()
    for a in (model.position, model.angle, model.velocity, model.contacts.fn, model.contacts.fs):
        h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()


def test_determinism_same_script_same_state():
    hashes = []
    for _ in range(2):
        model = _wall()
        model.cycle(400)
        hashes.append(_state_hash(model))
    assert hashes[0] == hashes[1]
