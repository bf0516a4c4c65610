"""Discrete exterior calculus: simplicial complexes, cochains, Hodge stars, Laplacians,
cohomology generators and sparse solvers. See docs/conventions.md for every sign rule."""

from dec.errors import SolverError, TopologyError  # isort: skip
from dec.complex import SimplicialComplex  # isort: skip
from dec.cochain import Cochain
from dec.cohomology import cohomology_basis, cohomology_generators
from dec.laplacian import laplacian, laplacian_parts
from dec.metric import dual_volumes, non_positive_star_entries, star, star_inverse, volumes

__all__ = [
    "Cochain",
    "SimplicialComplex",
    "SolverError",
    "TopologyError",
    "cohomology_basis",
    "cohomology_generators",
    "dual_volumes",
    "laplacian",
    "laplacian_parts",
    "non_positive_star_entries",
    "star",
    "star_inverse",
    "volumes",
]
