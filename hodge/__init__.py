"""Helmholtz-Hodge decompositions built on the :mod:`dec` layer."""

from hodge.explicit import Decomposer, Decomposition, decompose

__all__ = ["Decomposer", "Decomposition", "decompose"]
