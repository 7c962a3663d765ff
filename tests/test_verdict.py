"""The verdict of a solve (verdict.py, SolveResult.verdict): no convergence while blocks
still move, falling decided afresh in each solve, and the sentence that says it."""

import warnings

import numpy as np
import pytest

import blockdem as bd

UNIT = [(0, 0), (1, 0), (1, 1), (0, 1)]
RHO_G = 2600.0 * 9.81


def _base(model):
    return model.add_block([(-2, -1), (3, -1), (3, 0), (-2, 0)], fixed=True)


def test_a_block_dropped_onto_its_base_lands_and_settles_before_equilibrium():
    model = bd.Model(joint=bd.Coulomb(kn=1e10, ks=1e9, friction=30.0))
    _base(model)
    block = model.add_block(np.array(UNIT) + (0.0, 0.5))
    result = model.solve()
    print(f"dropped 0.5 m: {result.verdict}; centroid at y = {model.position[block, 1]:.6f} m")
    assert result.stable and len(result.falling) == 0
    assert model.position[block, 1] == pytest.approx(0.5, abs=1e-4)     # resting on y = 0
    assert model.contacts.fn.sum() == pytest.approx(model.mass[block] * 9.81, rel=1e-3)


def test_a_block_with_nothing_below_falls_and_the_rest_holds():
    model = bd.Model(joint=bd.Coulomb(kn=1e10, ks=1e9, friction=30.0))
    _base(model)
    resting = model.add_block(UNIT)
    falling = model.add_block(np.array(UNIT) + (5.0, 0.0))
    result = model.solve()
    print(result.verdict)
    assert result.converged and not result.stable
    assert result.falling.tolist() == [falling] and resting not in result.falling
    assert result.distance[0] == pytest.approx(-model.displacement[falling, 1], rel=1e-6)
    assert result.verdict.startswith(f"1 block falls: {falling} falls ")
    assert "; the rest is in equilibrium: ratio" in result.verdict


def test_falling_is_decided_afresh_in_each_solve():
    model = bd.Model(joint=bd.Coulomb(kn=1e10, ks=1e9, friction=30.0))
    block = model.add_block(UNIT)
    first = model.solve()
    assert first.falling.tolist() == [block]
    assert first.verdict.endswith("no other block is free to move")
    model.gravity = np.array([0.0, 0.0])
    model.set_velocity([block], (0.0, 0.0))
    second = model.solve()
    print(f"first: {first.verdict}\nsecond: {second.verdict}")
    assert second.stable and len(second.falling) == 0


def test_a_coasting_block_is_not_in_equilibrium():
    """No force acts on it, so its ratio is zero: only its motion shows it is not at
    rest."""
    model = bd.Model(gravity=(0.0, 0.0))
    block = model.add_block(UNIT)
    model.set_velocity([block], (0.01, 0.0))
    with pytest.warns(RuntimeWarning, match="NOT converged"):
        result = model.solve(max_steps=1000)
    print(result.verdict)
    assert not result.converged and result.verdict.startswith("NOT in equilibrium")
    assert result.unsettled.tolist() == [block] and "1 block still moving" in result.verdict


def test_in_situ_stress_of_the_wrong_sign_is_not_reported_converged():
    """Compression given positive: insitu warns that it is probably a sign mistake; the
    field is tension, the boundary tractions pull the rock mass apart and the blocks fly
    off, and solve says so."""
    model = bd.Model(gravity=(0.0, -9.81), joint=bd.Coulomb(kn=1e10, ks=1e9, friction=35.0))
    model.add_blocks(bd.cut(bd.box(-10, -10, 10, 10), [bd.JointSet(dip=30, spacing=2.0),
                                                       bd.JointSet(dip=120, spacing=2.5)]))
    with pytest.warns(bd.InputWarning, match="did you mean insitu"):
        model.insitu(2e6, 4e6, -0.5e6, gradient=(-0.5 * RHO_G, -RHO_G, 0.0), datum=10.0)
    for side in ("left", "right", "top", "bottom"):
        model.boundary("traction", side)
    model.boundary("roller", "bottom")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        result = model.solve(max_steps=3000)
    moved = np.hypot(*model.displacement.T)
    print(f"{result.verdict}; largest displacement {moved.max():.3g} m")
    assert not result.converged and not result.stable
    assert result.verdict.startswith("NOT in equilibrium")
    assert len(result.falling) > 0 and np.all(result.distance > 0.01)


def test_rest_is_a_distance_and_is_reported():
    model = bd.Model(joint=bd.Coulomb(friction=30.0))
    _base(model)
    model.add_block(UNIT)
    with pytest.raises(bd.BlockdemError, match="rest"):
        model.solve(rest=0.0)
    result = model.solve(rest=1e-6)
    assert result.stable and result.rest == 1e-6
    assert "moved less than 1e-06 m over the last 100 steps" in result.verdict
