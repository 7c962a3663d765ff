"""blockdem: a two-dimensional distinct element code for jointed rock.

    import blockdem as bd
    model = bd.Model(gravity=(0.0, -9.81), joint=bd.Coulomb(friction=30.0))
    model.add_blocks(bd.cut(bd.box(0, 0, 10, 10), [bd.JointSet(dip=30, spacing=1.0)]))
"""

from .errors import (BlockdemError, GeometryError, InstabilityError, MaterialError,
                     OverlapError, TimeStepError)
from .generate import JointSet, box, circle, cut, horseshoe
from .materials import Coulomb, Rock
from .model import ContactTable, History, Model, SolveResult
from .plot import plot, plot_history, save_figure
from .state import ContactKind, ContactState

__version__ = "0.1.0"

__all__ = [
    "BlockdemError", "GeometryError", "InstabilityError", "MaterialError", "OverlapError",
    "TimeStepError", "JointSet", "box", "circle", "cut", "horseshoe", "Coulomb", "Rock",
    "ContactTable", "History", "Model", "SolveResult", "ContactKind", "ContactState", "plot",
    "plot_history", "save_figure",
]
