"""The tutorial scripts of docs/tutorials run, pass their own assertions and print their result.

Each script asserts its key numbers, so exit status 0 is the real check; the expected line
guards against a script that silently stops early. They run as a user would run them (a fresh
interpreter), from a temporary directory, with warnings as errors like the rest of the suite.
"""

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
TUTORIALS = ROOT / "docs" / "tutorials"

EXPECTED = {
    "t01_dd_zero.py": "RESULT t01: d o d = 0 exactly",
    "t02_betti_fields.py": "RESULT t02: Klein bottle Z/2 [1, 2, 1], Z/3 [1, 1, 0]",
    "t03_hodge_stars.py": "RESULT t03: dim ker L_k = b_k for every positive star",
    "t04_explicit_torus.py": "RESULT t04: harmonic dim 2 = 2g, parts recovered",
    "t05_implicit_wireframe.py": "RESULT t05: harmonic dim 6 = 2g, spectral gap",
    "t06_harmonic_completion.py": "RESULT t06: one vector determines the harmonic field",
    "t07_open_surfaces.py": "RESULT t07: annulus e_theta/r and e_r/r at rate 1, holed torus "
                            "b1 = 3 both ways",
    "t08_hodgerank.py": "RESULT t08: HodgeRank scores recover the strengths, energies add up",
    "t09_point_clouds.py": "RESULT t09: Rips complexes: circle b1 = 1 at three scales, torus "
                           "b1 = 2",
    "t10_darcy.py": "RESULT t10: Darcy with Whitney forms, exact mass balance, pressure rate 2",
    "t11_flat_torus.py": "RESULT t11: flat torus du, dv to round-off; curved torus: both "
                         "decompositions agree",
}


def test_every_tutorial_is_tested():
    assert sorted(p.name for p in TUTORIALS.glob("t*.py")) == sorted(EXPECTED)


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_tutorial_runs(name, tmp_path):
    env = dict(os.environ, HODGE_TUTORIAL_OUT=str(tmp_path / "out"), MPLBACKEND="Agg",
               PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]))
    res = subprocess.run([sys.executable, "-W", "error", str(TUTORIALS / name)],
                         cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, f"{name} failed:\n{res.stdout}\n{res.stderr}"
    assert EXPECTED[name] in res.stdout, res.stdout
    if name == "t04_explicit_torus.py":
        png = tmp_path / "out" / "t04_explicit_torus.png"
        assert png.is_file() and png.stat().st_size > 10_000
