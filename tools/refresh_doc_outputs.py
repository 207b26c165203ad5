"""Re-run a documentation page and rewrite its ``output`` blocks with what now prints.

    PYTHONPATH=src python tools/refresh_doc_outputs.py docs/guides/study.md [...]

Runs the page exactly as ``tests/test_docs.py`` does (same parser, same
environment, a fresh temporary folder), prints a unified diff of every output
block that changed and writes the page back through a temporary file. Read the
diff: a changed number is a changed result, and the prose around it may need
the same change.
"""

from __future__ import annotations

import contextlib
import difflib
import io
import os
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

import test_docs as td  # noqa: E402  (the page runner the tests use)


def refresh(page: Path) -> int:
    text = page.read_text(encoding="utf-8")
    matches = list(td.FENCE.finditer(text))
    replacements: list[tuple[int, int, str, str]] = []
    namespace: dict[str, object] = {"__name__": "__docs__"}
    last_output = None
    with tempfile.TemporaryDirectory() as tmp:
        cwd = os.getcwd()
        os.chdir(tmp)
        try:
            for match, block in zip(matches, td.blocks(text), strict=True):
                where = f"{page}:{block.line}"
                if block.skipped:
                    continue
                if block.title == "output":
                    new = td.normalise(last_output or "")
                    if new != td.normalise(block.body):
                        replacements.append((match.start("body"), match.end("body"),
                                             match["indent"], new))
                        sys.stdout.writelines(difflib.unified_diff(
                            block.body.splitlines(True), [line + "\n" for line in
                                                          new.splitlines()],
                            f"{where} (page)", f"{where} (now)"))
                elif block.language in td.PYTHON:
                    out = io.StringIO()
                    with contextlib.redirect_stdout(out):
                        exec(compile(block.body, where, "exec"), namespace)
                    last_output = out.getvalue()
                elif block.language in td.SHELL:
                    last_output = "".join(td.run_railldv(c, Path(tmp), where)
                                          for c in td.shell_commands(block.body))
                elif block.title:
                    target = Path(tmp) / block.title
                    target.parent.mkdir(parents=True, exist_ok=True)
                    target.write_text(block.body + "\n", encoding="utf-8")
        finally:
            os.chdir(cwd)
    for start, end, indent, new in reversed(replacements):
        body = "".join(indent + line + "\n" if line else "\n" for line in new.splitlines())
        text = text[:start] + body + text[end:]
    if replacements:
        partial = page.with_name(page.name + ".partial")
        partial.write_text(text, encoding="utf-8")
        partial.replace(page)
    return len(replacements)


if __name__ == "__main__":
    os.environ.setdefault("MPLBACKEND", "Agg")
    for arg in sys.argv[1:]:
        print(f"{arg}: {refresh(Path(arg).resolve())} output block(s) rewritten")
