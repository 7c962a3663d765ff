"""Materials are validated when created, naming the parameter and its range."""

import math
import warnings

import pytest

import blockdem as bd
from blockdem.materials import JOINT_COLUMNS, joint_table


@pytest.mark.parametrize("kwargs, name", [
    (dict(kn=0.0), "kn"), (dict(ks=-1.0), "ks"), (dict(friction=90.0), "friction"),
    (dict(friction=-1.0), "friction"), (dict(cohesion=-1.0), "cohesion"),
    (dict(tension=float("nan")), "tension"), (dict(dilation=95.0), "dilation"),
    (dict(dilation_limit=-0.1), "dilation_limit"),
])
def test_bad_joint_parameters_named(kwargs, name):
    with pytest.raises(bd.MaterialError, match=rf"Coulomb\.{name} .*range"):
        bd.Coulomb(**kwargs)


@pytest.mark.parametrize("density", [0.0, -2600.0, float("inf"), "heavy"])
def test_bad_density(density):
    with pytest.raises(bd.MaterialError, match="density"):
        bd.Rock(density=density)


def test_joint_table_row():
    j = bd.Coulomb(kn=2e10, ks=1e9, friction=45.0, cohesion=1e5, tension=2e5, dilation=10.0)
    row = dict(zip(JOINT_COLUMNS, joint_table([j])[0]))
    assert row["tan_friction"] == pytest.approx(1.0)
    assert row["tan_dilation"] == pytest.approx(math.tan(math.radians(10.0)))
    assert math.isinf(row["dilation_limit"])


@pytest.mark.parametrize("make, meant", [
    (lambda: bd.Coulomb(friction=0.6), r"Coulomb\.friction = 0\.6 degrees is almost surely "
                                         r"in radians: did you mean friction=34\.38"),
    (lambda: bd.Rock(density=2.6), r"Rock\.density = 2\.6 kg/m\^3 is almost surely t/m\^3 .*"
                                   r"did you mean density=2600"),
])
def test_value_in_the_wrong_unit_warns_with_what_was_meant(make, meant):
    """Valid, so not refused, but a friction below 1.5 degrees reads as radians and a
    density below 100 kg/m^3 as t/m^3."""
    with pytest.warns(bd.InputWarning, match=meant):
        make()


def test_plausible_values_do_not_warn():
    with warnings.catch_warnings():
        warnings.simplefilter("error", bd.InputWarning)
        for friction in (0.0, 1.5, 5.0, 30.0, 89.0):
            bd.Coulomb(friction=friction)
        for density in (100.0, 1000.0, 2600.0):
            bd.Rock(density=density)
