"""Layer 5, the reproduction: every figure and table of the paper, theory against simulation,
in a report a researcher can read.

:func:`reproduce` (in :mod:`.reproduction`) writes it.

May import every layer below. Only the CLI imports it.
"""

from granulargas.report.reproduction import reproduce

__all__ = ["reproduce"]
