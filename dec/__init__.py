"""Discrete exterior calculus: simplicial complexes, cochains, Hodge stars, Laplacians."""

from dec.complex import SimplicialComplex
from dec.errors import SolverError, TopologyError

__all__ = ["SimplicialComplex", "SolverError", "TopologyError"]
