"""A time step above the stable limit is refused, with the limit named (SPEC section 4).

The limit is 2 / omega_max with omega_max^2 = 2 kn 1.25 P (1/m + R^2/I) per block
(integrate.block_dt_limits); a step at the default safety factor runs, one just above
the limit is refused before any step.
"""

import re

import pytest

import blockdem as bd


def _model():
    model = bd.Model(joint=bd.Coulomb(kn=1e10, ks=1e9))
    model.add_block([(-5, -1), (5, -1), (5, 0), (-5, 0)], fixed=True)
    model.add_block([(0, 0), (1, 0), (1, 1), (0, 1)])
    return model


def test_time_step_above_limit_is_refused_with_limit_in_message():
    model = _model()
    limit = model.dt_limit
    with pytest.raises(bd.TimeStepError) as err:
        model.dt = 1.01 * limit
    stated = float(re.search(r"stable limit ([0-9.eE+-]+) s", str(err.value)).group(1))
    print(f"limit {limit:.4g} s, message: {err.value}")
    assert abs(stated - limit) / limit < 1e-3
    assert model.step == 0


def test_time_step_below_limit_runs_and_default_uses_safety_factor():
    model = _model()
    assert model.dt == pytest.approx(0.5 * model.dt_limit, rel=1e-12)
    model.dt = 0.9 * model.dt_limit
    model.cycle(10)
    assert model.step == 10


def test_limit_matches_single_block_estimate():
    """For a 1 m square: I = m / 6, R the corner distance plus the 2 % rounding, and the
    perimeter is 4 m."""
    model = _model()
    m = 2600.0
    reach = 0.5 ** 0.5 + 0.02
    compliance = 1.0 / m + reach ** 2 / (m / 6.0)
    expected = 2.0 / (2.0 * 1e10 * 1.25 * 4.0 * compliance) ** 0.5
    assert abs(model.dt_limit - expected) / expected < 1e-12


@pytest.mark.parametrize("bad", [0.0, -1e-4, float("nan")])
def test_non_positive_time_step_is_refused(bad):
    with pytest.raises(bd.TimeStepError):
        _model().dt = bad
