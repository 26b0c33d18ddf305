"""Layer 5, the reproduction: every figure and table of the paper, theory against simulation,
in a report a researcher can read.

:func:`reproduce` (in :mod:`.reproduction`) writes it, from its parts: :mod:`.restitution`
(section 2), :mod:`.kinetics` (sections 3–4, theory), :mod:`.dsmc` (the paper's figures with
DSMC on top), :mod:`.edmd` (EDMD against DSMC and the theory), :mod:`.conclusion` (the paper's
conclusion table, measured), :mod:`.sim` (what those share: verdicts, runs through the cache),
:mod:`.sonine` (the Sonine expansion beyond a2),
:mod:`.clustering` (vortices and clusters in EDMD) and :mod:`.laws` (restitution laws beyond
the paper's), :mod:`.driven` (driven gases: the memory effects in DSMC), :mod:`.mixtures` (granular
mixtures: the species temperatures in DSMC against the theory); with
:mod:`.stability` (the tables of the linear stability theory),
:mod:`.context` (the output folder and the cache of runs), :mod:`.render`
(Markdown to one HTML page), :mod:`.tables` (the one Markdown table helper),
:mod:`.equations` (the paper's equation numbers) and
:mod:`.paper` (its printed values, for comparison). The validation documents of
``granulargas validate``: :mod:`.validation_doc` (DSMC, EDMD), :mod:`.validation_clustering`
and :mod:`.validation_laws`.

May import every layer below. Only the CLI imports it.
"""

from granulargas.report.reproduction import reproduce

__all__ = ["reproduce"]
