"""Sleeping blocks (Model.sleep = bd.Sleep()): quiet blocks stop being integrated and
the contacts between two of them stop being recomputed; they wake when a load changes
or a neighbour moves, and a solve with sleeping reaches the same equilibrium."""

import dataclasses
import math
import warnings

import numpy as np
import pytest

import blockdem as bd

G = 9.81


def stack(sleep=True):
    """Three 1 m blocks stacked on a fixed base."""
    model = bd.Model(gravity=(0.0, -G), joint=bd.Coulomb(kn=1e9, ks=1e8, friction=30.0))
    model.add_block([(-2, -1), (3, -1), (3, 0), (-2, 0)], fixed=True)
    for k in range(3):
        model.add_block([(0, k), (1, k), (1, k + 1), (0, k + 1)])
    if sleep:
        model.sleep = bd.Sleep(steps=50)
    return model


def wall(sleep):
    """A staggered wall of 1 m x 0.5 m bricks, 6 courses of 5, between fixed walls."""
    model = bd.Model(gravity=(0.0, -G), joint=bd.Coulomb(kn=1e9, ks=1e8, friction=31.0))
    model.add_block([(-1, -1), (6, -1), (6, 0), (-1, 0)], fixed=True)
    model.add_block([(-1, 0), (0, 0), (0, 4), (-1, 4)], fixed=True)
    model.add_block([(5, 0), (6, 0), (6, 4), (5, 4)], fixed=True)
    for k in range(6):
        edges = np.arange(6.0) if k % 2 == 0 else np.array([0, 0.5, 1.5, 2.5, 3.5, 4.5, 5])
        for x0, x1 in zip(edges[:-1], edges[1:]):
            model.add_block([(x0, 0.5 * k), (x1, 0.5 * k), (x1, 0.5 * k + 0.5),
                             (x0, 0.5 * k + 0.5)])
    if sleep:
        model.sleep = bd.Sleep()
    return model


def settled_stack():
    """The stack solved, then damped steps until its blocks sleep (a solve stops as
    soon as it converges, before every block has been quiet for 100 steps)."""
    model = stack()
    assert model.solve(ratio=1e-6).converged
    model.damping = 0.8
    model.cycle(300)
    return model


def test_resting_blocks_fall_asleep_and_stay_put():
    model = settled_stack()
    asleep = model.asleep
    assert asleep[1:].all() and not asleep[0]     # the fixed base is never "asleep"
    before = model.position.copy(), model.contacts.fn.copy()
    model.cycle(100)
    np.testing.assert_array_equal(model.position, before[0])        # not integrated
    np.testing.assert_array_equal(model.contacts.fn, before[1])     # contacts unchanged
    assert np.all(model.velocity == 0.0)


def test_excavating_the_support_wakes_the_blocks_above_and_they_fall_freely():
    model = settled_stack()
    assert model.asleep[1:].all()
    y0 = model.position[3, 1]
    model.remove([1, 2])                             # the two lower blocks go
    model.time = 0.0
    model.damping = 0.0
    dt = model.dt
    model.run(time=0.2)
    assert not model.asleep[3]
    fall = y0 - model.position[3, 1]
    # central differences from rest: x_N = g dt^2 N (N + 1) / 2 after N steps of dt, the
    # discrete free fall, met only if the block woke at the very first step
    steps = math.ceil(0.2 / dt - 1e-9)
    h = 0.2 / steps
    exact = 0.5 * G * h * h * steps * (steps + 1)
    assert abs(fall - exact) / exact < 1e-9


def test_a_neighbour_that_moves_wakes_a_sleeping_block():
    model = settled_stack()
    assert model.asleep[1:].all()
    model.set_velocity([3], (2.0, 0.0))              # the top block is pushed sideways
    model.cycle(5)
    assert not model.asleep[3]
    assert not model.asleep[2]                       # its neighbour feels it slide


def test_a_change_of_gravity_wakes_sleeping_blocks():
    model = settled_stack()
    assert model.asleep[1:].all()
    model.gravity = np.array([0.0, -2 * G])          # twice the load
    model.cycle(1)
    assert not model.asleep[1:].any()


def wall_and_slab(sleep):
    """The wall, and far off a heavy slab on a soft joint: a slow settlement that keeps
    the solve going long after the wall is at rest."""
    model = wall(sleep)
    model.add_block([(6, -1), (30, -1), (30, 0), (6, 0)], fixed=True)
    model.add_block([(20, 0), (26, 0), (26, 2), (20, 2)],
                    joint=bd.Coulomb(kn=1e7, ks=1e6, friction=31.0))
    return model


def test_solve_with_sleeping_reaches_the_same_equilibrium():
    awake, sleepy = wall_and_slab(False), wall_and_slab(True)
    sleepy.history("asleep", lambda m: int(m.asleep.sum()), every=20)
    a = awake.solve(ratio=1e-5)
    s = sleepy.solve(ratio=1e-5)
    assert a.converged and s.converged
    assert s.ratio < 1e-5                            # sleepers count in the ratio
    assert sleepy.histories["asleep"].value.max() >= 30      # of 33 bricks
    # sleepers hold unbalanced forces below 1e-5 / 2 of the mean applied force: what
    # they leave out is a fraction of the elastic settlement of that order (3e-7 seen)
    d_awake, d_sleepy = awake.displacement, sleepy.displacement
    scale = np.abs(d_awake).max()
    assert np.abs(d_sleepy - d_awake).max() < 1e-4 * scale
    # the kinetic energy a block has when it falls asleep is booked as damped
    assert abs(sleepy.energy["balance"] - awake.energy["balance"]) < 1e-6


def test_a_loose_sleeping_rule_is_checked_before_a_solve_converges():
    """Sleepers above the solve's target: once the awake blocks are balanced, solve wakes
    them all and goes on until every block is below the target."""
    awake, sleepy = wall_and_slab(False), wall_and_slab(True)
    sleepy.sleep = bd.Sleep(ratio=1e-4)              # ten times the target below
    sleepy.history("asleep", lambda m: int(m.asleep.sum()), every=20)
    a = awake.solve(ratio=1e-5)
    s = sleepy.solve(ratio=1e-5)
    assert a.converged and s.converged and s.ratio < 1e-5
    assert sleepy.histories["asleep"].value.max() >= 30
    scale = np.abs(awake.displacement).max()
    assert np.abs(sleepy.displacement - awake.displacement).max() < 1e-3 * scale


def test_damped_cycling_puts_a_settled_wall_to_sleep_without_moving_it():
    awake, sleepy = wall(False), wall(True)
    for model in (awake, sleepy):
        model.damping = 0.8
        model.cycle(3000)
    assert sleepy.asleep.mean() > 0.9
    scale = np.abs(awake.displacement).max()
    assert np.abs(sleepy.displacement - awake.displacement).max() < 1e-3 * scale


def test_sleeping_blocks_skip_their_narrow_phase():
    """Once all sleep, the narrow phase rows are not rewritten (the speed-up).  Asked of
    the contact lifecycle's own interface, on the model's state: no result shows it."""
    model = settled_stack()
    lifecycle = model._lifecycle
    lifecycle.out.codes[:] = -7                      # rows a skip would leave alone
    lifecycle.narrow(model._blocks, model._contacts, model._table(), model.sleep.steps)
    assert (lifecycle.out.codes == -7).all()


def test_checkpoint_with_sleeping_goes_on_bit_identically(tmp_path):
    one, two = wall(True), wall(True)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        for model in (one, two):
            model.damping = 0.8
            model.cycle(1500)
    assert one.asleep.any()
    one.save(tmp_path / "c.npz")
    back = bd.Model.load(tmp_path / "c.npz")
    assert back.sleep == one.sleep
    np.testing.assert_array_equal(back.asleep, one.asleep)
    back.cycle(300)
    two.cycle(300)
    np.testing.assert_array_equal(back.position, two.position)
    np.testing.assert_array_equal(back.contacts.fn, two.contacts.fn)


@pytest.mark.parametrize("kwargs", [dict(ratio=0.0), dict(ratio=1.5), dict(ratio=math.nan),
                                    dict(steps=0), dict(steps=2.5), dict(steps=True)])
def test_bad_sleep_rules_are_refused(kwargs):
    with pytest.raises(bd.BlockdemError, match="Sleep"):
        bd.Sleep(**kwargs)


def test_model_sleep_must_be_a_rule():
    model = stack(sleep=False)
    model.sleep = "yes"
    with pytest.raises(bd.BlockdemError, match="Model.sleep"):
        model.cycle(1)
    model.sleep = True                               # True: the default rule
    model.cycle(1)
    assert model.export_state()["meta"]["sleep"] == dataclasses.asdict(bd.Sleep())
