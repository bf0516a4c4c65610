"""Discrete exterior calculus: simplicial complexes, cochains, Hodge stars, Laplacians,
cohomology generators, sparse solvers, the projection core and the Hodge decomposition of
k-cochains on any complex. See docs/conventions.md for every sign rule."""

# Imports inside dec go one way (checked by tests/test_imports.py): complex imports cohomology,
# laplacian and metric; those import only each other (laplacian -> metric), _validate, errors
# and solvers, never complex; no module of dec imports this package, hodge or meshing. So the
# order below does not matter.
# registers the "amg" and "auto" solver backends of dec.solvers (pyamg is imported only when an
# AMG factor is built); dec.amg imports dec.solvers, not the other way round
from dec import amg as _amg  # noqa: F401
from dec.cochain import Cochain
from dec.cohomology import cohomology_basis, cohomology_generators
from dec.complex import SimplicialComplex
from dec.decomposition import CochainDecomposer, CochainDecomposition, hodge_decomposition
from dec.errors import SolverError, TopologyError
from dec.hodgerank import HodgeRank, hodgerank
from dec.laplacian import laplacian, laplacian_parts
from dec.metric import dual_volumes, non_positive_star_entries, star, star_inverse, volumes

__all__ = [
    "Cochain",
    "CochainDecomposer",
    "CochainDecomposition",
    "HodgeRank",
    "SimplicialComplex",
    "SolverError",
    "TopologyError",
    "cohomology_basis",
    "cohomology_generators",
    "dual_volumes",
    "hodge_decomposition",
    "hodgerank",
    "laplacian",
    "laplacian_parts",
    "non_positive_star_entries",
    "star",
    "star_inverse",
    "volumes",
]
