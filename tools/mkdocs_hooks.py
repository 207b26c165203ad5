"""MkDocs hooks for the railldv site (configured in ``mkdocs.yml``).

The package's docstrings use Sphinx roles (``:func:`simulate_track```), which
mkdocstrings renders literally as ``:func:`` followed by the code. This hook
drops the role prefix and the ``~.`` shorthand so the reference reads cleanly.
"""

from __future__ import annotations

import re

_ROLE = re.compile(r":(?:py:)?(?:func|class|mod|meth|data|attr|exc|obj):(?=<code)")
_TILDE = re.compile(r"(<code[^>]*>)~\.?")


def on_page_content(html: str, **_: object) -> str:
    """Strip Sphinx role prefixes from the rendered page."""
    return _TILDE.sub(r"\1", _ROLE.sub("", html))
