"""A guide's Python blocks say which names they take from earlier blocks (issue 14, item 15).

A guide's blocks form one session, interleaved with shell blocks: a reader who runs
a later block alone gets a NameError unless the block says what it needs. Every block that
uses a name it does not define, import or get from the builtins starts with
``# continues the Python blocks above: needs a, b, ...`` naming exactly those names, and the
page says at its top that its blocks are one session.
"""

from __future__ import annotations

import ast
import builtins
import re

import pytest
from test_docs import DOCS, blocks

# every guide with a Python block that takes names from an earlier one
PAGES = ["guides/configuration.md", "guides/dask.md", "guides/field-recording.md",
         "guides/find-sleepers-to-inspect.md", "guides/lab.md", "guides/quickstart.md",
         "guides/study.md"]
NOTE = re.compile(r"^# continues the Python blocks above: needs (?P<names>.+)$")


def needed_names(code: str) -> set[str]:
    """Names ``code`` reads without defining, importing or getting them from builtins."""
    tree = ast.parse(code)
    defined: set[str] = set()
    used: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Name):
            (defined if isinstance(node.ctx, ast.Store | ast.Del) else used).add(node.id)
        elif isinstance(node, ast.Import | ast.ImportFrom):
            defined.update((a.asname or a.name).split(".")[0] for a in node.names)
        elif isinstance(node, ast.FunctionDef | ast.ClassDef):
            defined.add(node.name)
        elif isinstance(node, ast.arg):
            defined.add(node.arg)
    return {n for n in used - defined if not hasattr(builtins, n)}


def test_needed_names_finds_what_a_block_takes_from_earlier_ones():
    assert needed_names("import numpy as np\nx = np.ones(3)\nprint(len(x))") == set()
    assert needed_names("y = rec.n + np.pi\nfor k in y: print(k)") == {"rec", "np"}
    assert needed_names("def f(a):\n    return a + b\n") == {"b"}


@pytest.mark.parametrize("page", PAGES)
def test_every_block_names_what_it_needs(page):
    text = (DOCS / page).read_text(encoding="utf-8")
    assert "Python blocks on this page are **one session**" in text
    wrong = []
    for block in blocks(text):
        if block.language != "python":
            continue
        needs = needed_names(block.body)
        first = block.body.splitlines()[0]
        note = NOTE.match(first)
        said = set() if note is None else {n.strip() for n in note["names"].split(",")}
        if said != needs:
            wrong.append((block.line, sorted(needs), sorted(said)))
    assert not wrong, wrong


def test_every_guide_whose_blocks_take_names_is_checked():
    pages = sorted(p.relative_to(DOCS).as_posix() for p in (DOCS / "guides").glob("*.md"))
    needy = [page for page in pages
             if any(b.language == "python" and needed_names(b.body)
                    for b in blocks((DOCS / page).read_text(encoding="utf-8")))]
    assert needy == sorted(PAGES)
