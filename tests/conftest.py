"""Test-session set-up.

Threaded OpenBLAS makes the dense tall-and-thin linear algebra of the tests (the dense oracle,
SVDs of sample matrices) several times slower on this 2-core machine than one thread; set the
thread count before numpy is imported by any test module (a user's own setting wins).
"""

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")
