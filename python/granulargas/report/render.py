"""The report as one self-contained HTML page: :func:`render_html` (Python-Markdown with
tables, inline CSS, figures embedded as data URIs, so the page needs no network) and
:func:`math_html` (exponents and indices written ``x^{2/5}``, ``a_2`` as ``<sup>``/``<sub>``,
outside code).

Layer 5 (report): imports only the foundation.
"""

from __future__ import annotations

import base64
import re
from pathlib import Path

_CSS = """
body{font-family:system-ui,-apple-system,'Segoe UI',sans-serif;max-width:1180px;margin:2em auto;
padding:0 1em;line-height:1.45;color:#222}
h1,h2,h3,h4{line-height:1.2}h2{border-bottom:1px solid #ccc;padding-bottom:.2em;margin-top:2em}
table{border-collapse:collapse;margin:1em 0;font-size:.9em}
th,td{border:1px solid #bbb;padding:.25em .5em;text-align:left;vertical-align:top}
th{background:#f0f0f0}tr:nth-child(even) td{background:#fafafa}
img{max-width:100%;height:auto}code{background:#f4f4f4;padding:0 .2em}
.agrees{color:#176117;font-weight:600}.differs{color:#a11;font-weight:600}
.display{font-family:ui-monospace,SFMono-Regular,Menlo,Consolas,monospace;white-space:pre;
overflow-x:auto;margin:1em 0 1em 2em}
"""


#: The report's plain-text mathematics (``β^{5/2}``, ``𝒩^-9.9``, ``τ_c(0)``, ``A_{kn}``) and
#: its HTML: superscripts and subscripts as ``<sup>``/``<sub>`` (no script, nothing to fetch).
_SUP = re.compile(r"\^(?:\{([^{}]*)\}|([−+-]?[0-9]+(?:\.[0-9]+)?(?:/[0-9]+)?|[^\W\d_]))")


_SUB_BRACED = re.compile(r"_\{([^{}]*)\}")


#: ``x_word`` for a one-letter base (optionally with a digit: ``a2_paper``) not inside a word,
#: so that identifiers such as ``packing_fraction`` stay as they are; the index may also be
#: one of the symbols :data:`_SUB_SYMBOLS` (``E_⊥``, ``L_∥``: the shear and heat modes).
_SUB_SYMBOLS = "⊥∥"
_SUB_WORD = re.compile(rf"(?<![\w.])([^\W\d_][0-9]?)_([^\W_]+|[{_SUB_SYMBOLS}])")


_VERBATIM = ("code", "pre", "script", "style")


def _minus(text: str) -> str:
    return text.replace("-", "−")


def math_html(html: str) -> str:
    """``html`` with the plain-text exponents and indices of its text rendered as ``<sup>`` and
    ``<sub>``; tags, attributes and ``<code>``/``<pre>`` are left as they are."""
    parts = re.split(r"(<[^>]*>)", html)
    depth = 0
    for i, part in enumerate(parts):
        if part.startswith("<"):
            m = re.match(r"<(/?)(\w+)", part)
            if m and m.group(2).lower() in _VERBATIM:
                depth += -1 if m.group(1) else 1
            continue
        if depth == 0 and part:
            part = _SUP.sub(lambda m: f"<sup>{_minus(m.group(1) or m.group(2))}</sup>", part)
            part = _SUB_BRACED.sub(r"<sub>\1</sub>", part)
            parts[i] = _SUB_WORD.sub(r"\1<sub>\2</sub>", part)
    return "".join(parts)


def render_html(markdown_text: str, out: Path) -> str:
    """The report as one self-contained HTML page: Markdown rendered by Python-Markdown
    (tables, table of contents), exponents and indices as superscripts and subscripts
    (:func:`math_html`), every figure embedded as a data URI."""
    import markdown

    text = markdown_text.replace("<!-- toc -->", "[TOC]")
    html = math_html(markdown.markdown(text, extensions=["tables", "toc", "sane_lists"]))

    def embed(m):
        src = m.group(2)
        path = out / src
        if not path.exists():
            raise FileNotFoundError(f"report figure {src} is missing")
        data = base64.b64encode(path.read_bytes()).decode()
        return f'{m.group(1)}"data:image/png;base64,{data}"'

    html = re.sub(r'(<img[^>]*?src=)"([^"]+\.png)"', embed, html)
    html = html.replace("<strong>agrees</strong>", '<span class="agrees">agrees</span>')
    html = html.replace("<strong>differs</strong>", '<span class="differs">differs</span>')
    title = "granulargas: Brilliantov &amp; Pöschel (2000) reproduced"
    return (
        f'<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
        f'<meta name="viewport" content="width=device-width, initial-scale=1">'
        f"<title>{title}</title><style>{_CSS}</style></head><body>\n{html}\n</body></html>\n"
    )
