"""dec.pages.small_pages: NumPy's huge-page advice is off inside, restored after (nested and
left alone when the user set NUMPY_MADVISE_HUGEPAGE)."""

import pytest

from dec import pages


def _advice():
    setter = pages._setter()
    prev = setter(False)                 # read the flag by setting it, then put it back
    setter(prev)
    return prev


pytestmark = pytest.mark.skipif(pages._setter() is None, reason="NumPy without the switch")


def test_off_inside_restored_after(monkeypatch):
    monkeypatch.delenv("NUMPY_MADVISE_HUGEPAGE", raising=False)
    setter = pages._setter()
    before = setter(True)
    try:
        with pages.small_pages():
            assert _advice() is False
            with pages.small_pages():            # nested: still off, and off after it
                assert _advice() is False
            assert _advice() is False
        assert _advice() is True
        with pytest.raises(RuntimeError):        # restored on an exception too
            with pages.small_pages():
                raise RuntimeError
        assert _advice() is True
    finally:
        setter(before)


def test_the_users_setting_wins(monkeypatch):
    monkeypatch.setenv("NUMPY_MADVISE_HUGEPAGE", "1")
    setter = pages._setter()
    before = setter(True)
    try:
        with pages.small_pages():
            assert _advice() is True
    finally:
        setter(before)
