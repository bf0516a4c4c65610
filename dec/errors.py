"""Named exceptions of the project (imported by ``dec``, ``hodge`` and ``meshing``)."""

from __future__ import annotations


class TopologyError(ValueError):
    """The input has the wrong topology for the operation.

    Raised for non-manifold, open (where closed is needed), non-orientable inputs, or a
    topology that differs from the one expected (e.g. a band whose Betti numbers differ from
    those of its level set). The message names the first offending simplex or the numbers
    that differ, and says what to change.
    """


class SolverError(RuntimeError):
    """An iterative or direct solve failed; the message gives iterations and residual."""

    def __init__(self, message: str, *, iterations: int | None = None,
                 residual: float | None = None) -> None:
        super().__init__(message)
        self.iterations = iterations
        self.residual = residual
