"""A first run says it compiles the kernels instead of sitting at 0 (issue 14, item 8)."""

from __future__ import annotations

import importlib.util
import subprocess
import sys
import textwrap
from contextlib import contextmanager

import pytest
from typer.testing import CliRunner

import railldv.cli._common as common
from railldv.cli import app

KERNEL = textwrap.dedent("""
    import numba

    @numba.njit(cache=True)
    def twice(x):
        return 2.0 * x
""")


@pytest.fixture
def kernel_module(tmp_path, monkeypatch):
    """A fresh module with one disk-cached numba kernel, never compiled before."""
    path = tmp_path / "railldv_test_kernel_mod.py"
    path.write_text(KERNEL)
    monkeypatch.syspath_prepend(str(tmp_path))
    spec = importlib.util.spec_from_file_location("railldv_test_kernel_mod", path)
    module = importlib.util.module_from_spec(spec)
    monkeypatch.setitem(sys.modules, "railldv_test_kernel_mod", module)
    spec.loader.exec_module(module)
    return module


def test_an_uncompiled_kernel_is_found_and_a_compiled_one_is_not(kernel_module, tmp_path):
    name = "railldv_test_kernel_mod"
    assert common.kernels_uncompiled([name]) == [name]
    assert kernel_module.twice(2.0) == 4.0  # compiles, writes the disk cache
    assert common.kernels_uncompiled([name]) == []
    # a new process finds it on disk: no compiling on the second run
    code = ("import sys; sys.path.insert(0, sys.argv[1]); from railldv.cli._common import "
            f"kernels_uncompiled; print(kernels_uncompiled([{name!r}]))")
    out = subprocess.run([sys.executable, "-c", code, str(tmp_path)], capture_output=True,
                         text=True, timeout=300, check=True).stdout
    assert out.strip() == "[]"


def test_a_warm_cache_says_nothing_to_compile():
    # the test session has run railldv's kernels at least once in its cache folder
    code = ("import numpy as np; from railldv.separation import separate; "
            "from railldv.config import load_config; "
            "separate(np.sin(np.arange(2000) / 7.0), 20e3, load_config('ballasted').separation)"
            "; from railldv.cli._common import kernels_uncompiled; "
            "print(kernels_uncompiled(['railldv.separation._kalman', "
            "'railldv.separation.filters']))")
    runs = [subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                           timeout=600, check=True).stdout.strip() for _ in range(2)]
    assert runs[1] == "[]"


def test_railldvs_kernels_are_all_seen():
    # every module listed holds at least one disk-cached kernel (a rename would hide one)
    import importlib

    for name in common.KERNEL_MODULES:
        module = importlib.import_module(name)
        assert any(getattr(getattr(o, "_cache", None), "_cache_file", None) is not None
                   for o in vars(module).values()), name


def test_the_bar_says_compiling_until_the_first_task_is_done(kernel_module, monkeypatch):
    seen = []

    class Bar:
        tasks = (type("T", (), {"id": 0}),)

        def update(self, task, **kw):
            seen.append(kw)

    @contextmanager
    def fake_bar(description, total):
        seen.append({"description": description})
        yield Bar()

    monkeypatch.setattr(common, "progress_bar", fake_bar)
    with common.work_bar("simulating", 4, ["railldv_test_kernel_mod"]) as update:
        update(0)
        update(1)
        update(2)
    assert seen[0] == {"description": f"simulating: {common.COMPILING}"}
    descriptions = [kw["description"] for kw in seen[1:] if "description" in kw]
    assert descriptions == ["simulating"]  # once, at the first finished task
    kernel_module.twice(1.0)
    seen.clear()
    with common.work_bar("simulating", 4, ["railldv_test_kernel_mod"]) as update:
        update(1)
    assert seen[0] == {"description": "simulating"}


def test_quick_help_gives_honest_times():
    text = " ".join(CliRunner().invoke(app, ["study", "--help"],
                                       env={"COLUMNS": "200"}).output.split())
    assert "about a minute" not in text
    assert "first run" in text and "compil" in text
