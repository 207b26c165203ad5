"""HTML report: content, escaping, atomic write, and rendering in headless Chromium."""

from __future__ import annotations

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from railldv.config import load_config
from railldv.report.html import Report

sys.path.insert(0, str(Path(__file__).parents[1]))
from _browser import render


def _report(tmp_path: Path) -> Path:
    fig, ax = plt.subplots()
    ax.plot(np.arange(10), np.arange(10) ** 2)
    fig.savefig(tmp_path / "fig.png")
    plt.close(fig)
    frame = pd.DataFrame({"speed_kmh": [2.0, 4.0], "method": ["ours", "<direct>"]})
    report = Report("Study <test>")
    report.heading("Table").table(frame, caption="speeds").figure("fig.png", "a parabola")
    report.paragraph("Optimal speed 12 km/h", css_class="key")
    return report.write(tmp_path / "report.html", config_toml=load_config().to_toml())


def test_report_content_and_escaping(tmp_path):
    text = _report(tmp_path).read_text()
    assert "<title>Study &lt;test&gt;</title>" in text
    assert "&lt;direct&gt;" in text and "<direct>" not in text
    assert '<img src="fig.png"' in text
    assert "rail_pad_stiffness_n_per_m" in text
    assert "railldv " in text


def test_report_renders_in_headless_chromium(tmp_path):
    path = _report(tmp_path)
    png = tmp_path / "shot.png"
    dom = render(path, png)
    assert "Optimal speed 12 km/h" in dom
    image = plt.imread(png)
    assert image.shape[0] > 100 and image.std() > 0.01  # not a blank page
