"""Errors that blockdem raises on bad input or an unstable run.

Every error names its culprit (block id, vertex, parameter and allowed range), so a
user script fails at the line that caused it, not somewhere inside a time step.
"""


class BlockdemError(ValueError):
    """Base class of every error blockdem raises on purpose."""


class GeometryError(BlockdemError):
    """A polygon that is not a valid block: non-finite, zero area, self-intersecting."""


class MaterialError(BlockdemError):
    """A material or joint-set parameter outside its allowed range."""


class OverlapError(BlockdemError):
    """Blocks that overlap where they must not (initial assembly or add_block)."""


class TimeStepError(BlockdemError):
    """A time step above the stable limit, or a non-positive time."""


class InstabilityError(BlockdemError):
    """A run that went unstable; the model keeps its last good state."""


class InputWarning(UserWarning):
    """Input that is valid but almost surely a mistake (a unit, a sign, a model started
    out of equilibrium); the message says what was probably meant."""
