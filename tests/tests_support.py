"""Helpers shared by the tests."""

import os

#: The validation tier runs at full size when GG_FULL=1.
FULL = os.environ.get("GG_FULL") == "1"
