"""HTML reports written beside the tables and figures they show.

A :class:`Report` is built section by section and written atomically as one
self-contained page (CSS inline, figures referenced by relative path so the
output folder can be moved or zipped as a whole). Every report ends with the
resolved configuration and the package version that produced it.
"""

from __future__ import annotations

import datetime as _dt
import html
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from railldv.fileio import write_text_atomic
from railldv.provenance import package_version

_CSS = """
body { font-family: system-ui, -apple-system, Segoe UI, Roboto, sans-serif; margin: 2rem auto;
       max-width: 72rem; color: #1d2733; line-height: 1.45; padding: 0 1rem; }
h1 { border-bottom: 3px solid #2b6cb0; padding-bottom: .3rem; }
h2 { margin-top: 2.2rem; color: #2b4c7e; }
.table-scroll { max-width: 100%; overflow-x: auto; margin: .8rem 0; }
table { border-collapse: collapse; font-size: .9rem; }
th, td { border: 1px solid #c9d3df; padding: .25rem .6rem; text-align: right; }
th { background: #edf2f7; vertical-align: bottom; max-width: 9rem; white-space: normal; }
td { white-space: nowrap; }
td.text, th.text { text-align: left; }
figure { margin: 1rem 0; }
figure img { max-width: 100%; border: 1px solid #e2e8f0; }
figcaption { font-size: .9rem; color: #4a5568; }
pre { background: #f7fafc; border: 1px solid #e2e8f0; padding: .8rem; overflow-x: auto;
      font-size: .8rem; }
.note { background: #fffbea; border-left: 4px solid #d69e2e; padding: .5rem .9rem; }
.key { background: #ebf8ff; border-left: 4px solid #3182ce; padding: .6rem 1rem;
       font-size: 1.05rem; }
footer { margin-top: 3rem; font-size: .8rem; color: #718096; }
"""


def _whole_numbers(column: pd.Series) -> bool:
    if not pd.api.types.is_float_dtype(column):
        return False
    finite = column[np.isfinite(column)]
    return bool(len(finite)) and bool((finite == np.round(finite)).all()) and bool(
        (finite.abs() < 1e15).all())


def _table_html(frame: pd.DataFrame, float_format: str) -> str:
    """The table inside a horizontally scrolling box: a table wider than the page scrolls
    within it instead of running off the page."""
    head = "".join(
        f'<th class="{"text" if not pd.api.types.is_numeric_dtype(frame[c]) else ""}">'
        f"{html.escape(str(c))}</th>"
        for c in frame.columns
    )
    # a column of whole numbers (speeds 2, 4, ... km/h; counts) reads "2", not "2.000"
    whole = [_whole_numbers(frame.iloc[:, j]) for j in range(frame.shape[1])]
    rows = []
    # by column, not iterrows: a row of mixed types would turn the integer counts into floats
    for i in range(len(frame)):
        cells = []
        for j in range(frame.shape[1]):
            value = frame.iat[i, j]
            if isinstance(value, float):
                cells.append(f"<td>{format(value, 'g' if whole[j] else float_format)}</td>")
            elif isinstance(value, int | bool | np.integer | np.bool_):
                cells.append(f"<td>{value}</td>")
            else:
                cells.append(f'<td class="text">{html.escape(str(value))}</td>')
        rows.append("<tr>" + "".join(cells) + "</tr>")
    return (f'<div class="table-scroll"><table><thead><tr>{head}</tr></thead>'
            f"<tbody>{''.join(rows)}</tbody></table></div>")


@dataclass
class Report:
    """An HTML report, built in order with the methods below."""

    title: str
    parts: list[str] = field(default_factory=list)

    def heading(self, text: str) -> Report:
        self.parts.append(f"<h2>{html.escape(text)}</h2>")
        return self

    def paragraph(self, text: str, *, css_class: str | None = None) -> Report:
        cls = f' class="{css_class}"' if css_class else ""
        self.parts.append(f"<p{cls}>{html.escape(text)}</p>")
        return self

    def table(self, frame: pd.DataFrame, *, caption: str = "", float_format: str = ".3f",
              headers: dict[str, str] | None = None) -> Report:
        """A table; ``headers`` maps column names to what the reader sees (with units)."""
        if headers:
            frame = frame.rename(columns=headers)
        if caption:
            self.parts.append(f"<p><strong>{html.escape(caption)}</strong></p>")
        self.parts.append(_table_html(frame, float_format))
        return self

    def figure(self, path: str | Path, caption: str, *, relative_to: Path | None = None) -> Report:
        """A figure; ``relative_to`` is the report's folder: ``path`` (absolute, or relative
        to the working directory like the folder) is linked relative to it, so the page works
        wherever the folder is moved (``--out results`` must not give ``results/...``)."""
        src = Path(path)
        if relative_to is not None:
            src = Path(os.path.relpath(os.path.abspath(src), os.path.abspath(relative_to)))
        self.parts.append(
            f'<figure><img src="{html.escape(src.as_posix())}" alt="{html.escape(caption)}">'
            f"<figcaption>{html.escape(caption)}</figcaption></figure>"
        )
        return self

    def code(self, text: str) -> Report:
        self.parts.append(f"<pre>{html.escape(text)}</pre>")
        return self

    def render(self, *, config_toml: str | None = None) -> str:
        body = "\n".join(self.parts)
        if config_toml is not None:
            body += "\n<h2>Resolved configuration</h2>\n" + f"<pre>{html.escape(config_toml)}</pre>"
        stamp = _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%d %H:%M UTC")
        return (
            "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<title>{html.escape(self.title)}</title><style>{_CSS}</style></head><body>"
            f"<h1>{html.escape(self.title)}</h1>\n{body}\n"
            f"<footer>railldv {html.escape(package_version())} · {stamp} · method after "
            "Zeng, Núñez &amp; Li (2024), doi:10.1111/mice.13150</footer></body></html>\n"
        )

    def write(self, path: str | Path, *, config_toml: str | None = None) -> Path:
        """Write the report atomically and return its path."""
        return write_text_atomic(path, self.render(config_toml=config_toml))
