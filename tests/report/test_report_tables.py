"""Report tables: readable headers with units, values in the figures' units, and a table wider
than the page scrolls in its own box instead of running off it (issue 14, items 5 and 6)."""

from __future__ import annotations

import re
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import pandas as pd

sys.path.insert(0, str(Path(__file__).parents[1]))
sys.path.insert(0, str(Path(__file__).parents[1] / "studies"))
from _browser import FLAGS, chromium
from test_findings import _study

from railldv.config import load_config
from railldv.report.html import Report
from railldv.report.study import build_report, per_speed_table
from railldv.studies import quick_settings


def _page() -> str:
    return build_report(_study(), load_config("vtrack"), quick_settings()).render()


def _headers(page: str) -> list[str]:
    return re.findall(r"<th[^>]*>([^<]*)</th>", page)


def test_every_table_sits_in_a_scroll_box():
    page = _page()
    tables = page.count("<table>")
    assert tables >= 4
    assert page.count('<div class="table-scroll"><table>') == tables
    assert ".table-scroll { max-width: 100%; overflow-x: auto;" in page


def test_study_headers_are_words_with_units_not_column_names():
    headers = _headers(_page())
    assert not [h for h in headers if "_" in h], headers  # no speed_kmh, rms_noise_m_s_mean, ...
    assert headers.count("speed [km/h]") >= 3
    assert "RMS speckle noise, mean [mm/s]" in headers
    assert "CPU per segment [ms]" in headers or "sweep" not in headers


def test_whole_number_columns_read_as_whole_numbers():
    frame = pd.DataFrame({"speed_kmh": [2.0, 20.0], "corr": [0.5, 1.0],
                          "snr_db": [np.nan, -3.0], "n": [3, 4]})
    page = Report("t").table(frame, float_format=".3f").render()
    cells = re.findall(r"<td[^>]*>([^<]*)</td>", page)
    # speeds print "2", the correlations keep their digits (1.000 next to 0.500), NaN stays
    assert cells == ["2", "0.500", "nan", "3", "20", "1.000", "-3", "4"]
    study = _page()
    assert "<td>2.000</td>" not in study and "<td>2</td>" in study


def test_per_speed_velocities_in_mm_per_s_like_the_figures():
    result = _study()
    table = per_speed_table(result.snr_summary)
    np.testing.assert_allclose(table["RMS speckle noise, mean [mm/s]"],
                               result.snr_summary["rms_noise_m_s_mean"] * 1e3)
    np.testing.assert_allclose(table["true SNR, median [dB]"], result.snr_summary["snr_db_median"])


def test_a_wide_table_stays_within_1280_px_in_chromium(tmp_path):
    wide = pd.DataFrame({f"a long column header number {i} [unit]": [123456.789]
                         for i in range(30)})
    page = Report("wide").table(wide).render()
    probe = ("<script>window.onload = () => document.body.setAttribute('data-width', "
             "document.documentElement.scrollWidth);</script></body>")
    path = tmp_path / "wide.html"
    path.write_text(page.replace("</body>", probe), encoding="utf-8")
    with tempfile.TemporaryDirectory() as profile:
        dom = subprocess.run(
            [chromium(), *FLAGS, f"--user-data-dir={profile}", "--window-size=1280,900",
             "--virtual-time-budget=2000", "--dump-dom", path.resolve().as_uri()],
            check=True, capture_output=True, text=True, timeout=120).stdout
    width = int(re.search(r'data-width="(\d+)"', dom).group(1))
    assert width <= 1280, width  # the page does not scroll sideways: the table's box does
