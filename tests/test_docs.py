"""The documentation runs: every code block of every page is executed, and the site builds.

Conventions for fenced code blocks in ``docs/*.md`` (see ``docs/developing.md``):

- ``python`` blocks run in one namespace per page, in a fresh temporary working
  directory (the same folder for every block of the page).
- ``bash``/``console``/``sh`` blocks hold ``railldv`` commands only (a leading
  ``$ `` and ``\\`` continuations are allowed, ``#`` comments are skipped); each
  runs through ``python -m railldv`` in that folder and must exit with 0.
- A block titled ``output`` (````` ```text title="output" `````) must equal what
  the block before it printed (trailing spaces ignored).
- Any other block with a file name as its title (````` ```toml title="mapping.toml" `````)
  is written to that file in the folder before later blocks run; an untitled
  ``toml`` block must at least parse.
- A block whose title starts with ``not run`` (````` ```bash title="not run: ..." `````)
  is shown but not executed. Keep these few: an install line, a cluster address.

Pages under ``docs/api/`` hold no examples and are only built.
"""

from __future__ import annotations

import contextlib
import importlib.util
import io
import os
import re
import shlex
import subprocess
import sys
import tomllib
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
PAGES = sorted(p for p in DOCS.rglob("*.md") if "api" not in p.relative_to(DOCS).parts)

FENCE = re.compile(
    r"^(?P<indent>[ ]*)(?P<fence>`{3,})(?P<info>[^`\n]*)\n"
    r"(?P<body>.*?)^(?P=indent)(?P=fence)[ \t]*$",
    re.MULTILINE | re.DOTALL,
)
TITLE = re.compile(r'title="(?P<title>[^"]*)"')
SHELL = {"bash", "console", "sh", "shell"}
PYTHON = {"python", "py"}


@dataclass(frozen=True)
class Block:
    language: str
    title: str
    body: str
    line: int
    indent: str = ""
    span: tuple[int, int] = (0, 0)  # the body's character range in the page

    @property
    def skipped(self) -> bool:
        return self.title.startswith("not run")


def blocks(text: str) -> list[Block]:
    """The fenced code blocks of a Markdown page, in order."""
    found = []
    for match in FENCE.finditer(text):
        info = match["info"].strip()
        language = info.split(maxsplit=1)[0].lstrip(".{").lower() if info else ""
        title = TITLE.search(info)
        indent = len(match["indent"])
        body = "\n".join(line[indent:] for line in match["body"].splitlines())
        found.append(Block(language, title["title"] if title else "", body,
                           text.count("\n", 0, match.start()) + 1, match["indent"],
                           match.span("body")))
    return found


def shell_commands(body: str) -> list[str]:
    """Commands of a shell block: continuations joined, prompts and comments dropped."""
    commands, current = [], ""
    for raw in body.splitlines():
        line = raw.strip()
        if not current and (not line or line.startswith("#")):
            continue
        if not current:
            line = line.removeprefix("$ ")
        if line.endswith("\\"):
            current += line[:-1] + " "
            continue
        commands.append(current + line)
        current = ""
    if current:
        commands.append(current)
    return commands


def railldv_env() -> dict[str, str]:
    env = dict(os.environ, MPLBACKEND="Agg", COLUMNS="100", NO_COLOR="1")
    src = str(ROOT / "src")
    env["PYTHONPATH"] = os.pathsep.join(p for p in (src, env.get("PYTHONPATH")) if p)
    return env


def run_railldv(command: str, cwd: Path, where: str) -> str:
    argv = shlex.split(command, comments=True)
    assert argv and argv[0] == "railldv", (
        f"{where}: shell blocks hold railldv commands only; mark others "
        f'```bash title="not run: <reason>"```, got {command!r}'
    )
    done = subprocess.run([sys.executable, "-m", "railldv", *argv[1:]], cwd=cwd,
                          env=railldv_env(), capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, (
        f"{where}: {command!r} exited {done.returncode}\n{done.stdout}\n{done.stderr}"
    )
    return done.stdout


def normalise(text: str) -> str:
    return "\n".join(line.rstrip() for line in text.strip("\n").splitlines())


def run_page(page: Path, folder: Path) -> Iterator[tuple[Block, str]]:
    """Run a page's blocks in ``folder`` (the working directory) and yield every
    ``output`` block with what the block before it printed."""
    namespace: dict[str, object] = {"__name__": "__docs__"}
    last_output: str | None = None
    for block in blocks(page.read_text(encoding="utf-8")):
        where = f"{page.relative_to(ROOT)}:{block.line}"
        if block.skipped:
            continue
        if block.title == "output":
            assert last_output is not None, f"{where}: an output block follows no run block"
            yield block, last_output
        elif block.language in PYTHON:
            out = io.StringIO()
            with contextlib.redirect_stdout(out):
                exec(compile(block.body, where, "exec"), namespace)
            last_output = out.getvalue()
        elif block.language in SHELL:
            last_output = "".join(run_railldv(c, folder, where)
                                  for c in shell_commands(block.body))
        elif block.title:
            target = folder / block.title
            target.parent.mkdir(parents=True, exist_ok=True)
            target.write_text(block.body + "\n", encoding="utf-8")
        elif block.language == "toml":
            tomllib.loads(block.body)


@pytest.mark.parametrize("page", PAGES, ids=lambda p: str(p.relative_to(DOCS)))
def test_page_examples_run(page: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("MPLBACKEND", "Agg")
    for block, printed in run_page(page, tmp_path):
        assert normalise(printed) == normalise(block.body), (
            f"{page.relative_to(ROOT)}:{block.line}: printed output differs from the page\n"
            f"--- printed\n{printed}"
        )


def test_block_parser_conventions() -> None:
    text = (
        '```bash title="not run: install"\npip install railldv\n```\n\n'
        "```console\n$ railldv config show \\\n    --set a.b=1  # comment\n```\n\n"
        '  ```toml title="m.toml"\n  a = 1\n  ```\n'
    )
    found = blocks(text)
    assert [b.language for b in found] == ["bash", "console", "toml"]
    assert found[0].skipped and not found[1].skipped
    assert shell_commands(found[1].body) == ["railldv config show  --set a.b=1  # comment"]
    assert found[2].title == "m.toml" and found[2].body == "a = 1"


@pytest.mark.skipif(
    any(importlib.util.find_spec(m) is None
        for m in ("mkdocs", "material", "mkdocstrings", "mkdocstrings_handlers")),
    reason="mkdocs, mkdocs-material or mkdocstrings[python] is not installed "
    "(pip install -e '.[docs]')",
)
def test_site_builds_strict(tmp_path: Path) -> None:
    done = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(tmp_path)],
        cwd=ROOT, env=dict(railldv_env(), NO_MKDOCS_2_WARNING="1"), capture_output=True,
        text=True, timeout=600,
    )
    assert done.returncode == 0, done.stdout + done.stderr
    assert (tmp_path / "index.html").is_file()


KEY_ROW = re.compile(
    r"^\|[^|]*\|[^|]*\|\s*`(?P<key>[a-z_]+\.[a-z0-9_]+)`\s*\|[^|]*\|\s*(?P<value>[^|]+?)\s*\|$"
)


def test_models_page_defaults_match_vtrack() -> None:
    """Every 'symbol | quantity | key | unit | default' row of models.md is the vtrack value."""
    from railldv import load_config

    config = load_config("vtrack").model_dump()
    rows = [m for line in (DOCS / "models.md").read_text(encoding="utf-8").splitlines()
            if (m := KEY_ROW.match(line))]
    assert len(rows) >= 45, "the tables of models.md were not found"
    for row in rows:
        section, key = row["key"].split(".")
        assert key in config[section], f"models.md names unknown key {row['key']}"
        actual = config[section][key]
        if isinstance(actual, str):
            assert row["value"] == actual, row["key"]
        else:
            assert float(row["value"]) == pytest.approx(float(actual), rel=1e-12), row["key"]


@pytest.mark.parametrize(("command", "unit"), [
    ("simulate", "[km/h]"), ("speckle", "[km/h]"), ("speckle", "[s]"), ("separate", "[Hz]"),
    ("synth-recording", "[km/h]"), ("calibrate", "[p0 / f, p0 * f]"),
])
def test_command_help_shows_units(command: str, unit: str, tmp_path: Path) -> None:
    """Rich markup must not swallow a unit such as [km/h] in the --help text."""
    out = run_railldv(f"railldv {command} --help", tmp_path, f"railldv {command} --help")
    assert unit in out
