"""The exception hierarchy, mapped from the Rust core in one place.

``PlanningError`` and its subclasses mean "the inputs were valid but the
stage could not produce a safe result"; bad inputs raise ``ValueError``
subclasses (``InvalidInputError``) whose message names the argument.
"""

from __future__ import annotations


class InvalidInputError(ValueError):
    """An argument is malformed (shape, dtype, NaN, out of bounds, blocked, Δ < 0)."""


class PlanningError(RuntimeError):
    """A planning stage failed on valid input. ``stage`` names the stage."""

    stage = "planning"

    def __init__(self, message: str, *, partial: object | None = None):
        super().__init__(message)
        self.partial = partial


class NoPathError(PlanningError):
    """Start and goal are not connected by any Δ-safe path in the search space."""

    stage = "search"


class SearchLimitError(NoPathError):
    """The search hit ``max_expansions`` or ``timeout`` before finding a path."""


class UnrepresentablePathError(NoPathError):
    """The planner found a path that is Δ-safe in exact arithmetic, but no
    float64 waypoints near it keep Δ (e.g. a passage exactly 2Δ wide whose
    centre line is not a float), and no path keeps Δ plus the rounding
    margin (``OccupancyGrid.rounding_margin``)."""


class SmoothingError(PlanningError):
    """The smoothing QP could not produce a certified Δ-safe smooth path.

    ``partial`` holds the unsmoothed (still certified) joint path when
    available; the message says what failed (QP status, SQP iterations).
    """

    stage = "smoothing"


class RetimingError(PlanningError):
    """The path cannot be time-parameterised within the limits.

    ``constraint`` names the limit that made it infeasible (``"velocity"``,
    ``"acceleration"``, ``"torque"``, ``"solver"``) and ``index`` the path
    grid point (or sample) where it happened, when known.
    """

    stage = "retiming"

    def __init__(
        self,
        message: str,
        *,
        constraint: str | None = None,
        index: int | None = None,
        partial: object | None = None,
    ):
        super().__init__(message, partial=partial)
        self.constraint = constraint
        self.index = index
