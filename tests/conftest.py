"""Shared test settings. Validation tests (``-m validation``) run at a small size by default and
at full size with GG_FULL=1 (see ``tests_support.FULL``)."""

from hypothesis import settings

settings.register_profile("ci", max_examples=60, deadline=None)
settings.load_profile("ci")
