"""Helmholtz-Hodge decompositions built on the :mod:`dec` layer: explicit (triangle meshes,
report Section 1) and implicit (level sets on tetrahedral bands, report Section 2)."""

from hodge.completion import Completion, harmonic_completion
from hodge.explicit import Decomposer, Decomposition, decompose
from hodge.implicit import ImplicitDecomposer, ImplicitDecomposition, decompose_implicit

__all__ = [
    "Completion",
    "Decomposer",
    "Decomposition",
    "ImplicitDecomposer",
    "ImplicitDecomposition",
    "decompose",
    "decompose_implicit",
    "harmonic_completion",
]
