"""A run that goes unstable stops with a message naming the step, the blocks and the
likely cause, and the model is rolled back to its last good state."""

import numpy as np
import pytest

import blockdem as bd

UNIT = [(0, 0), (1, 0), (1, 1), (0, 1)]


def _stack():
    model = bd.Model(joint=bd.Coulomb(kn=1e10, ks=1e9, friction=30.0))
    model.add_block([(-2, -1), (3, -1), (3, 0), (-2, 0)], fixed=True)
    for k in range(3):
        model.add_block(np.array(UNIT) + (0.1 * k, k))
    return model


def _good_state(model):
    assert np.isfinite(model.position).all() and np.isfinite(model.velocity).all()
    # the world vertices were placed anew where the rolled-back blocks are
    from shapely.geometry import Polygon
    for i in range(model.n_blocks):
        centroid = Polygon(model.vertices(i)).centroid
        assert np.allclose((centroid.x, centroid.y), model.position[i], atol=1e-9)
    model.cycle(10)                      # it can go on
    assert np.isfinite(model.position).all()


def test_non_finite_velocity_stops_with_step_and_block():
    model = _stack()
    model.cycle(20)
    good = model.velocity.copy()
    model.gravity = np.array([0.0, np.nan])      # as a broken user load would
    with pytest.raises(bd.InstabilityError, match=r"step 21: non-finite.*blocks \[[0-9, ]*2"):
        model.cycle(5)
    assert model.step == 20 and np.array_equal(model.velocity, good)
    model.gravity = np.array([0.0, -9.81])
    _good_state(model)


@pytest.mark.parametrize("factor, why", [(3.0, "energy grew"), (10.0, "passed through")])
def test_time_step_above_limit_is_caught_when_forced(factor, why, monkeypatch):
    """The public dt is refused above the limit; a default step beyond it (as a wrong
    limit or safety factor would give) grows energy or blows up, and is caught."""
    import blockdem.model

    model = _stack()
    model.cycle(1)
    monkeypatch.setattr(blockdem.model, "SAFETY_FACTOR", factor)
    with pytest.raises(bd.InstabilityError, match=rf"unstable at step \d+: .*{why}.*time step") as err:
        model.cycle(5000)
    monkeypatch.undo()
    print(err.value)
    assert model.step % 1000 == 0 or model.step == 1
    _good_state(model)


def test_block_passing_through_another_is_caught():
    model = _stack()
    model.cycle(5)
    model.set_velocity(3, (0.0, -0.6 / model.dt))    # 0.6 m into the block below in a step
    with pytest.raises(bd.InstabilityError, match=r"passed through.*blocks \[3"):
        model.cycle(3)
    assert model.position[3, 1] > 2.4        # rolled back to before the plunge
    model.set_velocity(3, (0.0, 0.0))
    _good_state(model)
