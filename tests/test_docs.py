"""The Sphinx documentation builds without a single warning (``-W --keep-going``).

The same command as in docs/installation.md, into a temporary directory (docs/_build is not
touched). autodoc imports every documented module, so a broken docstring, a module that fails
to import or a dangling cross-reference in a page fails this test.
"""

import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"

API_MODULES = [
    "dec", "dec.complex", "dec.cochain", "dec.metric", "dec.laplacian", "dec.cohomology",
    "dec.solvers", "dec.primitives", "dec.geometry", "dec.projection", "dec.boundary",
    "dec.decomposition", "dec.hodgerank", "dec.files", "dec.amg",
    "hodge", "hodge.core", "hodge.explicit", "hodge.operators", "hodge.primal", "hodge.implicit",
    "hodge.implicit_operators", "hodge.completion", "hodge.implicit_inputs",
    "hodge.batch", "hodge.distributed", "hodge.clitools",
    "meshing", "meshing.shapes", "meshing.band", "meshing.marching", "meshing.io",
    "meshing.repair", "meshing.memory",
]


def test_docs_build_without_warnings(tmp_path):
    out = tmp_path / "html"
    res = subprocess.run(
        [sys.executable, "-m", "sphinx", "-W", "--keep-going", "-b", "html", str(DOCS), str(out)],
        cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stdout[-4000:] + res.stderr
    assert "WARNING" not in res.stderr and "ERROR" not in res.stderr, res.stderr
    for page in ("index", "installation", "quickstart", "tutorials", "conventions", "explicit",
                 "implicit", "meshing", "topology", "performance", "api"):
        assert (out / f"{page}.html").is_file(), page
    api = (out / "api.html").read_text(encoding="utf-8")
    for mod in API_MODULES:
        assert f'id="module-{mod}"' in api, f"{mod} missing from the API reference"
    assert 'id="module-hodge.reference"' not in api     # the test oracle is not public API


def test_api_page_and_tutorials_page_cover_everything():
    api = (DOCS / "api.rst").read_text(encoding="utf-8")
    documented = re.findall(r"^\.\. automodule:: (\S+)", api, flags=re.M)
    assert set(API_MODULES) <= set(documented)
    assert "hodge.reference" not in documented
    page = (DOCS / "tutorials.md").read_text(encoding="utf-8")
    for script in sorted((DOCS / "tutorials").glob("t*.py")):
        assert f"{{literalinclude}} tutorials/{script.name}" in page, script.name
