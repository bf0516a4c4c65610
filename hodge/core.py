"""The projection core of every decomposition: re-exported from :mod:`dec.projection`, where
it lives so that the generic layer can use it too (imports go downwards: ``hodge -> dec``).

See :mod:`dec.projection` and docs/architecture.md.
"""

from dec.projection import (
    GRAM_RANK_TOL,
    HARMONIC_TOL,
    Check,
    HarmonicCertificate,
    HarmonicSpace,
    HodgeDecomposer,
    HodgeDecomposition,
    HodgeReport,
    InnerProduct,
    OperatorRange,
    PointwiseRange,
    ProjectionCore,
    Range,
)

__all__ = [
    "GRAM_RANK_TOL",
    "HARMONIC_TOL",
    "Check",
    "HarmonicCertificate",
    "HarmonicSpace",
    "HodgeDecomposer",
    "HodgeDecomposition",
    "HodgeReport",
    "InnerProduct",
    "OperatorRange",
    "PointwiseRange",
    "ProjectionCore",
    "Range",
]
