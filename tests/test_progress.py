"""Progress bars and Ctrl-C: a long loop shows tqdm's bar when asked, and an interrupt
stops at the end of a step with the model intact."""

import os
import signal

import numpy as np
import pytest

import blockdem as bd
from blockdem import progress


def _model():
    model = bd.Model()
    model.add_block([(-2, -1), (3, -1), (3, 0), (-2, 0)], fixed=True)
    model.add_block([(0, 0), (1, 0), (1, 1), (0, 1)])
    return model


def test_bar_shows_steps_time_and_ratio(capsys, monkeypatch):
    monkeypatch.setattr(progress, "UPDATE_EVERY", 10)
    monkeypatch.setattr(progress, "MIN_INTERVAL", 0.0)
    model = _model()
    model.solve(ratio=1e-6, progress=True)
    err = capsys.readouterr().err
    assert "solve" in err and "ratio=" in err and "t=" in err


# released from where it was placed, touching (Model.run warns: static before dynamic)
@pytest.mark.filterwarnings("ignore::blockdem.InputWarning")
def test_no_bar_when_turned_off(capsys):
    model = _model()
    model.progress = False
    model.run(time=0.05)
    assert capsys.readouterr().err == ""


def test_ctrl_c_stops_at_the_end_of_a_step():
    model = _model()
    model.cycle(10)

    def interrupt(m):                        # Ctrl-C arrives during step 15
        if m.step == 15:
            os.kill(os.getpid(), signal.SIGINT)
        return m.step

    model.history("interrupt", interrupt, every=1)
    with pytest.raises(KeyboardInterrupt, match="after step 15"):
        model.run(time=1.0)
    assert model.step == 15 and np.isfinite(model.position).all()
    model.cycle(5)                           # it goes on
    assert model.step == 20
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
