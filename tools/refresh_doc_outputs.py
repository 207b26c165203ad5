"""Re-run a documentation page and rewrite its ``output`` blocks with what now prints.

    PYTHONPATH=src python tools/refresh_doc_outputs.py docs/guides/study.md [...]

Runs the page with the runner of ``tests/test_docs.py`` (same parser, same
environment, a fresh temporary folder), prints a unified diff of every output
block that changed and writes the page back through a temporary file. Read the
diff: a changed number is a changed result, and the prose around it may need
the same change.
"""

from __future__ import annotations

import difflib
import os
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

import test_docs as td  # noqa: E402  (the page runner the tests use)


def refresh(page: Path) -> int:
    text = page.read_text(encoding="utf-8")
    changed: list[tuple[td.Block, str]] = []
    with tempfile.TemporaryDirectory() as tmp:
        cwd = os.getcwd()
        os.chdir(tmp)
        try:
            for block, printed in td.run_page(page, Path(tmp)):
                new = td.normalise(printed)
                if new != td.normalise(block.body):
                    changed.append((block, new))
                    where = f"{page}:{block.line}"
                    sys.stdout.writelines(difflib.unified_diff(
                        [line + "\n" for line in block.body.splitlines()],
                        [line + "\n" for line in new.splitlines()],
                        f"{where} (page)", f"{where} (now)"))
        finally:
            os.chdir(cwd)
    for block, new in reversed(changed):
        start, end = block.span
        body = "".join(block.indent + line + "\n" if line else "\n"
                       for line in new.splitlines())
        text = text[:start] + body + text[end:]
    if changed:
        partial = page.with_name(page.name + ".partial")
        partial.write_text(text, encoding="utf-8")
        partial.replace(page)
    return len(changed)


if __name__ == "__main__":
    os.environ.setdefault("MPLBACKEND", "Agg")
    for arg in sys.argv[1:]:
        print(f"{arg}: {refresh(Path(arg).resolve())} output block(s) rewritten")
