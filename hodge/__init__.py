"""Helmholtz-Hodge decompositions built on the :mod:`dec` layer: explicit (triangle meshes,
report Section 1), DEC 1-cochains (:mod:`hodge.primal`) and implicit (level sets on
tetrahedral bands, report Section 2), each an instance of the projection core
:mod:`dec.projection` (one report type with a harmonic certificate that can fail)."""

from hodge.completion import Completion, harmonic_completion
from hodge.core import HarmonicCertificate, HodgeDecomposer, HodgeDecomposition, HodgeReport
from hodge.explicit import Decomposer, Decomposition, decompose
from hodge.implicit import ImplicitDecomposer, ImplicitDecomposition, decompose_implicit

__all__ = [
    "Completion",
    "Decomposer",
    "Decomposition",
    "HarmonicCertificate",
    "HodgeDecomposer",
    "HodgeDecomposition",
    "HodgeReport",
    "ImplicitDecomposer",
    "ImplicitDecomposition",
    "decompose",
    "decompose_implicit",
    "harmonic_completion",
]
