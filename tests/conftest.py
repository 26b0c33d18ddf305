"""Shared test settings. Validation tests (``-m validation``) run at a small size by default and
at full size with GG_FULL=1 (see ``tests_support.FULL``). Slow tests (``-m slow``: a run, a
subprocess or a long quadrature; those marked, and every test that uses one of the module
fixtures that simulate, :data:`SLOW_FIXTURES`) are left out by ``make check``."""

from hypothesis import settings

settings.register_profile("ci", max_examples=60, deadline=None)
settings.load_profile("ci")


#: Fixtures that run simulations (a small reproduction, a clustered EDMD gas): their tests are slow.
SLOW_FIXTURES = {"small_run", "small", "clustered"}


def pytest_collection_modifyitems(config, items):
    import pytest

    for item in items:
        if SLOW_FIXTURES & set(getattr(item, "fixturenames", ())):
            item.add_marker(pytest.mark.slow)
