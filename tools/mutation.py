"""Mutation testing of the core numerics: dynamics, separation, processing (issue 20).

    python tools/mutation.py run [--module M]... [--sample N] [--kernel-sample N] [--seed S]
    python tools/mutation.py table            # the per-module kill-rate table of the last runs
    python tools/mutation.py survivors        # the diff of every surviving mutant

Not part of CI (minutes to hours of CPU). Two passes per module, each with the
module's own fast test subset (``MODULES`` below):

* python: mutmut 3 (``mutmut run``) over every plain Python function. mutmut
  rewrites each function into a trampoline, which numba cannot compile, so it
  leaves decorated functions alone: the ``@njit`` kernels are not mutated here.
* kernel: the ``@njit`` functions, with mutmut's own mutation operators, but
  each mutant is written into the source file and compiled by numba exactly as
  in production (JIT on); the test subset runs in a fresh process with a numba
  cache from which the mutated module and its njit callers are removed.

``--sample N`` draws a fixed, seeded random subset of N mutants per module and
pass (0: all of them); the table states how many were drawn of how many.
Work files live in ``.mutation/`` (ignored by git); results accumulate in
``.mutation/results.json`` keyed by mutant, so a later run re-tests the same
mutants (same seed) against the current tests.
"""

from __future__ import annotations

import argparse
import difflib
import json
import os
import random
import shutil
import subprocess
import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
WORK = ROOT / ".mutation"
RESULTS = WORK / "results.json"
PYTHON = sys.executable


@dataclass(frozen=True)
class Module:
    """One package under test: its files, its fast tests, and what the tests skip."""

    package: str
    tests: tuple[str, ...]
    deselect: tuple[str, ...] = ()
    #: kernel file -> tests that reach its njit functions (run with -x, fastest first)
    kernel_tests: dict[str, tuple[str, ...]] = field(default_factory=dict)
    #: kernel file -> modules whose njit functions call into it (their cache goes stale)
    njit_callers: dict[str, tuple[str, ...]] = field(default_factory=dict)


_SEP = "tests/separation"

MODULES = {
    "dynamics": Module(
        package="src/railldv/dynamics",
        tests=("tests/dynamics",),
        # CLI round trips (15-30 s each, file I/O): the physics tests below cover the code
        deselect=("tests/dynamics/test_dynamics_cli.py",),
        kernel_tests={
            "kernels.py": (
                "tests/dynamics/test_dynamics_mode_shapes.py",
                "tests/dynamics/test_dynamics_contact.py",
                "tests/dynamics/test_dynamics_closed_forms.py",
                "tests/dynamics/test_dynamics_newmark.py",
                "tests/dynamics/test_dynamics_quasistatic.py",
            ),
            "modal.py": (
                "tests/dynamics/test_dynamics_newmark.py",
                "tests/dynamics/test_dynamics_closed_forms.py",
            ),
        },
        njit_callers={"kernels.py": ("modal",)},
    ),
    "separation": Module(
        package="src/railldv/separation",
        tests=("tests/separation", "tests/test_fuzz.py"),
        deselect=(
            # 150 s of statsmodels fitting; the other statsmodels comparisons stay
            "tests/separation/test_estimate.py::test_default_orders_on_a_sleeper_signal_agree_with_statsmodels",
            "tests/separation/test_cli_separate.py",
        ),
        kernel_tests={
            "filters.py": (f"{_SEP}/test_filters.py", f"{_SEP}/test_step3_response.py"),
            "spikes.py": (f"{_SEP}/test_spikes.py",),
            "_lagged.py": (f"{_SEP}/test_imputation.py", f"{_SEP}/test_estimate.py"),
            "_kalman.py": (f"{_SEP}/test_imputation.py", f"{_SEP}/test_method.py"),
            "_arma_prior.py": (f"{_SEP}/test_imputation.py",),
            "_exp.py": (f"{_SEP}/test_smoother.py",),
            "_estimate.py": (f"{_SEP}/test_estimate.py",),
        },
        # every kernel module's callers (the one-call kernel _fused calls them all); the
        # modules whose kernels are mutated are listed in kernel_tests above
        njit_callers={"filters.py": ("robust", "wiener", "_fused"),
                      "spikes.py": ("_fused",),
                      "_lagged.py": ("_kalman", "_estimate", "_fused"),
                      "_kalman.py": ("_fused",),
                      "_arma_prior.py": ("_kalman", "_fused"),
                      "_exp.py": ("smoother", "robust", "wiener", "_fused"),
                      "_estimate.py": ("_fused",)},
    ),
    "processing": Module(
        package="src/railldv/processing",
        tests=("tests/processing",),
        # a 30 s simulated-run fixture per mutant; the lab and synthetic-signal tests stay
        deselect=("tests/processing/test_pipeline_synthetic.py",),
    ),
}

PYTEST_ARGS = ("-p", "no:cacheprovider", "-q", "-W", "ignore::DeprecationWarning")


def _env(**extra: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "NUMBA_DISABLE_JIT")}
    env.update(MPLBACKEND="Agg", OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", **extra)
    return env


def _sync_tree(dest: Path) -> None:
    """Copy src/ and tests/ into ``dest`` (mtimes kept, so unchanged files stay unchanged)."""
    for name in ("src", "tests"):
        shutil.copytree(ROOT / name, dest / name, dirs_exist_ok=True, copy_function=shutil.copy2,
                        ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))


def _sample(names: list[str], n: int, seed: int) -> list[str]:
    """The first ``n`` of a seeded shuffle: a larger sample contains every smaller one."""
    names = sorted(names)
    random.Random(seed).shuffle(names)
    return sorted(names if n <= 0 else names[:n])


def _load_results() -> dict[str, dict]:
    return json.loads(RESULTS.read_text()) if RESULTS.exists() else {}


def _save_results(new: dict[str, dict]) -> None:
    """Merge ``new`` into what is on disk (passes may run side by side), via a temporary file."""
    WORK.mkdir(exist_ok=True)
    merged = {**_load_results(), **new}
    tmp = RESULTS.with_suffix(f".{os.getpid()}.tmp")
    tmp.write_text(json.dumps(merged, indent=1, sort_keys=True))
    tmp.replace(RESULTS)


# ---------------------------------------------------------------- python pass (mutmut)

def _mutmut_config(mod: Module) -> str:
    args = list(PYTEST_ARGS)
    for d in mod.deselect:
        args += ["--deselect" if "::" in d else "--ignore", d]
    lines = [
        "[tool.mutmut]",
        'source_paths = ["src"]',
        f'only_mutate = ["{mod.package}/*"]',
        f"pytest_add_cli_args = {json.dumps(args)}",
        f"pytest_add_cli_args_test_selection = {json.dumps(list(mod.tests))}",
        "timeout_multiplier = 5.0",
        "timeout_constant = 5.0",
        "use_git_change_detection = false",
    ]
    return "\n".join(lines) + "\n"


def _prepare_mutmut_dir(name: str, mod: Module) -> Path:
    work = WORK / name
    work.mkdir(parents=True, exist_ok=True)
    _sync_tree(work)
    text = (ROOT / "pyproject.toml").read_text()
    config = text.split("[tool.mutmut]")[0] + "\n" + _mutmut_config(mod)
    (work / "pyproject.toml").write_text(config)
    return work


_LIST_MUTANTS = """
import json, sys
from pathlib import Path
from mutmut.mutation.file_mutation import mutate_file_contents
from mutmut.utils.format_utils import get_mutant_name
names = []
for path in sorted(Path(sys.argv[1]).glob("*.py")):
    code = path.read_text(encoding="utf-8")
    names += [get_mutant_name(path, n) for n in mutate_file_contents(str(path), code).mutant_names]
print(json.dumps(names))
"""


def _survivors(results: dict, name: str, kind: str) -> list[str]:
    return sorted(k for k, r in results.items() if r["module"] == name and r["pass"] == kind
                  and r.get("after", r["status"]) in ("survived", "suspicious", "not checked"))


def _record(results: dict, key: str, entry: dict, again: bool, field: str = "after") -> None:
    """A first result goes to ``status``; a re-test of a survivor to ``field``."""
    if again:
        entry = {**results[key], field: entry["status"]}
    results[key] = entry
    _save_results({key: entry})


def run_python_pass(name: str, mod: Module, sample: int, seed: int, results: dict,
                    again: bool = False) -> None:
    work = _prepare_mutmut_dir(name, mod)
    listed = subprocess.run([PYTHON, "-c", _LIST_MUTANTS, mod.package], cwd=work, env=_env(),
                            capture_output=True, text=True, check=True)
    everything = json.loads(listed.stdout)
    chosen = _survivors(results, name, "python") if again else _sample(everything, sample, seed)
    if not chosen:
        return
    print(f"[{name}/python] {len(chosen)} of {len(everything)} mutants", flush=True)
    # PYTHONPATH lets subprocesses of tests import the mutants too. The folder must exist
    # before mutmut starts: Python caches "no importer" for a missing sys.path entry, and
    # the tests would then import the editable install, unmutated (no test reaches a mutant).
    (work / "mutants" / "src").mkdir(parents=True, exist_ok=True)
    env = _env(NUMBA_CACHE_DIR=str(work / "numba-cache"), PYTHONPATH=str(work / "mutants" / "src"))
    mutmut = str(Path(PYTHON).with_name("mutmut"))
    done = subprocess.run([mutmut, "run", "--max-children", "2", *chosen], cwd=work, env=env)
    if done.returncode != 0:  # e.g. the clean run failed: no verdict on any mutant
        raise SystemExit(f"mutmut failed in {work} (exit {done.returncode}); nothing recorded")
    exit_codes: dict[str, int | None] = {}
    for meta in (work / "mutants" / mod.package).glob("*.py.meta"):
        exit_codes.update(json.loads(meta.read_text())["exit_code_by_key"])
    from mutmut.stats import status_by_exit_code
    for key in chosen:
        _record(results, key, {"module": name, "pass": "python", "population": len(everything),
                               "status": status_by_exit_code[exit_codes.get(key)]}, again)


def mutmut_diff(name: str, key: str) -> str:
    shown = subprocess.run([str(Path(PYTHON).with_name("mutmut")), "show", key], cwd=WORK / name,
                           env=_env(), capture_output=True, text=True)
    return shown.stdout


# ---------------------------------------------------------------- kernel pass (numba)

_KERNEL_MUTANTS = """
import json, sys
import libcst as cst
from mutmut.mutation import file_mutation as fm

def is_njit(dec):
    d = dec.decorator
    d = d.func if isinstance(d, cst.Call) else d
    return isinstance(d, cst.Name) and d.value == "njit"

class KernelVisitor(fm.MutationVisitor):
    # mutmut skips every decorated function; here only the @njit ones are mutated
    def _skip_node_and_children(self, node):
        if isinstance(node, cst.FunctionDef):
            return not (node.decorators and all(is_njit(d) for d in node.decorators))
        return super()._skip_node_and_children(node)

path = sys.argv[1]
render = set(json.loads(sys.argv[2])) if len(sys.argv) > 2 else set()  # positions to write out
code = open(path, encoding="utf-8").read()
module = cst.parse_module(code)
wrapper = cst.metadata.MetadataWrapper(module)
ignored = fm.get_ignored_lines(path, code, wrapper, None)
visitor = KernelVisitor(fm.mutation_operators, ignored, None)
module = wrapper.visit(visitor)
counts, out = {}, []
for position, m in enumerate(visitor.mutations):
    func = m.contained_by_top_level_function
    if func is None:
        continue
    fname = func.name.value
    counts[fname] = counts.get(fname, 0) + 1
    entry = {"function": fname, "index": counts[fname], "position": position}
    if position in render:
        entry["code"] = fm.deep_replace(module, m.original_node, m.mutated_node).code
    out.append(entry)
print(json.dumps(out))
"""


def _kernel_files(mod: Module) -> list[str]:
    return sorted(mod.kernel_tests)


def _dotted(mod: Module, file: str) -> str:
    return mod.package.removeprefix("src/").replace("/", ".") + "." + file.removesuffix(".py")


def _stale_cache(cache: Path, stems: list[str]) -> None:
    """Drop numba's cached machine code of these modules (numba does not track njit callees)."""
    for entry in cache.rglob("*.nb[ic]"):
        if entry.name.split(".", 1)[0] in stems:
            entry.unlink()


def _pytest(tests: tuple[str, ...], cwd: Path, cache: Path, timeout_s: float,
            boundscheck: bool = False) -> tuple[str, float, str]:
    cmd = [PYTHON, "-m", "pytest", *PYTEST_ARGS, "-x", *tests]
    env = _env(NUMBA_CACHE_DIR=str(cache), PYTHONPATH=str(cwd / "src"),
               RAILLDV_KERNEL_CACHE_KEY="file",  # callers' caches are dropped here instead
               NUMBA_BOUNDSCHECK="1" if boundscheck else "0")
    t0 = os.times()
    proc = subprocess.Popen(cmd, cwd=cwd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True, start_new_session=True)
    try:
        out, _ = proc.communicate(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, 9)
        out, _ = proc.communicate()
        return "timeout", timeout_s, out
    t1 = os.times()
    cpu = (t1.children_user - t0.children_user) + (t1.children_system - t0.children_system)
    if proc.returncode == 0:
        return "survived", cpu, out
    if proc.returncode == 1:
        if "numba.core.errors" in out or "TypingError" in out:
            return "killed (numba cannot compile)", cpu, out
        if boundscheck and "IndexError: index is out of bounds" in out:
            return "killed (bounds check)", cpu, out
        return "killed", cpu, out
    if proc.returncode < 0:  # the mutant crashed the test process (a segfault in numba code)
        return "killed (crash)", cpu, out
    return "suspicious", cpu, out


def run_kernel_pass(name: str, mod: Module, sample: int, seed: int, results: dict,
                    again: bool = False, boundscheck: bool = False) -> None:
    if not mod.kernel_tests:
        return
    work = WORK / f"{name}-kernels"
    work.mkdir(parents=True, exist_ok=True)
    _sync_tree(work)
    shutil.copy2(ROOT / "pyproject.toml", work / "pyproject.toml")
    warm = work / ("numba-warm-boundscheck" if boundscheck else "numba-warm")
    pkg = work / mod.package
    mutants: list[tuple[str, str, dict]] = []
    for file in _kernel_files(mod):
        listed = subprocess.run([PYTHON, "-c", _KERNEL_MUTANTS, str(pkg / file)], cwd=work,
                                env=_env(), capture_output=True, text=True, check=True)
        for m in json.loads(listed.stdout):
            key = f"{_dotted(mod, file)}.{m['function']}__kernel_{m['index']}"
            mutants.append((key, file, m))
    by_key = {k: (f, m) for k, f, m in mutants}
    chosen = _survivors(results, name, "kernel") if again else _sample(list(by_key), sample, seed)
    if not chosen:
        return
    for file in sorted({by_key[k][0] for k in chosen}):  # the code of the chosen mutants only
        wanted = sorted(by_key[k][1]["position"] for k in chosen if by_key[k][0] == file)
        rendered = subprocess.run(
            [PYTHON, "-c", _KERNEL_MUTANTS, str(pkg / file), json.dumps(wanted)],
            cwd=work, env=_env(), capture_output=True, text=True, check=True)
        for m in json.loads(rendered.stdout):
            if "code" in m:
                by_key[f"{_dotted(mod, file)}.{m['function']}__kernel_{m['index']}"] = (file, m)
    print(f"[{name}/kernel] {len(chosen)} of {len(by_key)} mutants", flush=True)
    clean_cpu: dict[str, float] = {}
    for file in sorted({by_key[k][0] for k in chosen}):
        status, cpu, out = _pytest(mod.kernel_tests[file], work, warm, 1800, boundscheck)
        if status != "survived":
            raise SystemExit(f"clean run of the tests of {file} fails:\n{out[-3000:]}")
        clean_cpu[file] = cpu
        print(f"  clean {file}: {cpu:.1f} s CPU", flush=True)
    for i, key in enumerate(chosen, 1):
        file, m = by_key[key]
        target = pkg / file
        original = target.read_text(encoding="utf-8")
        with tempfile.TemporaryDirectory(dir=WORK) as tmp:
            cache = Path(tmp) / "numba"
            shutil.copytree(warm, cache)
            callers = [file.removesuffix(".py"), *mod.njit_callers.get(file, ())]
            _stale_cache(cache, callers)
            try:
                target.write_text(m["code"], encoding="utf-8")
                # compilation of the mutated module is extra work on top of the clean run
                status, cpu, _ = _pytest(mod.kernel_tests[file], work, cache,
                                         3 * clean_cpu[file] + 120, boundscheck)
            finally:
                target.write_text(original, encoding="utf-8")
        where = f"{mod.package}/{file}"
        diff = "".join(difflib.unified_diff(original.splitlines(True), m["code"].splitlines(True),
                                            f"a/{where}", f"b/{where}", n=1))
        _record(results, key, {"module": name, "pass": "kernel", "population": len(by_key),
                               "status": status, "diff": diff}, again,
                "boundscheck" if boundscheck else "after")
        print(f"  {i}/{len(chosen)} {key}: {status} ({cpu:.0f} s)", flush=True)


# ---------------------------------------------------------------- report

_KILLED = ("killed", "killed (numba cannot compile)", "killed (bounds check)", "killed (crash)",
           "timeout")


def _kill_rate(statuses: list[str]) -> str:
    tested = [st for st in statuses if st not in ("no tests", "not checked")]
    killed = sum(st in _KILLED for st in tested)
    return f"{100 * killed / len(tested):.0f} %" if tested else "-"


def table(results: dict[str, dict]) -> str:
    """Per module and pass: how many were drawn, what became of them, the kill rate.

    ``after`` is the re-test of the survivors against the current tests (``run --survivors``);
    a timeout counts as killed (the clean tests finish well within the limit).
    """
    head = ("| module | pass | sampled / all | killed | numba cannot compile | timeout "
            "| no tests | survived before / after | kill rate before | after "
            "| after, compiling mutants only |")
    lines = [head, "|" + "---|" * 11]
    for name in MODULES:
        for kind in ("python", "kernel"):
            rows = [r for r in results.values() if r["module"] == name and r["pass"] == kind]
            if not rows:
                continue
            before = [r["status"] for r in rows]
            after = [r.get("after", r["status"]) for r in rows]
            lines.append(
                f"| {name} | {kind} | {len(rows)} / {rows[0]['population']} "
                f"| {sum(st.startswith('killed') for st in before)} "
                f"| {before.count('killed (numba cannot compile)')} | {before.count('timeout')} "
                f"| {before.count('no tests')} "
                f"| {before.count('survived')} / {after.count('survived')} "
                f"| {_kill_rate(before)} | {_kill_rate(after)} "
                f"| {_kill_rate([st for st in after if st != 'killed (numba cannot compile)'])} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawTextHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="run the mutants (cached in .mutation/results.json)")
    run.add_argument("--module", action="append", choices=sorted(MODULES))
    run.add_argument("--pass", dest="passes", action="append", choices=("python", "kernel"))
    run.add_argument("--sample", type=int, default=0, help="python mutants per module (0: all)")
    run.add_argument("--kernel-sample", type=int, default=0,
                     help="kernel mutants per module (0: all)")
    run.add_argument("--seed", type=int, default=20)
    run.add_argument("--survivors", action="store_true",
                     help="re-test only the recorded survivors against the current tests")
    run.add_argument("--boundscheck", action="store_true",
                     help="with --survivors: re-test the kernel survivors with NUMBA_BOUNDSCHECK=1 "
                          "(finds out-of-bounds mutants; recorded apart, not in the table)")
    sub.add_parser("table", help="print the per-module kill-rate table")
    sub.add_parser("survivors", help="print the diff of every surviving mutant")
    args = parser.parse_args(argv)
    results = _load_results()
    if args.command == "run":
        for name in args.module or list(MODULES):
            mod = MODULES[name]
            passes = args.passes or ["python", "kernel"]
            if "python" in passes:
                run_python_pass(name, mod, args.sample, args.seed, results, args.survivors)
            if "kernel" in passes:
                run_kernel_pass(name, mod, args.kernel_sample, args.seed, results,
                                args.survivors, args.boundscheck)
        print(table(results))
    elif args.command == "table":
        print(table(results))
    else:
        for key, r in sorted(results.items()):
            if r.get("after", r["status"]) == "survived":
                diff = r.get("diff") or mutmut_diff(r["module"], key)
                print(f"## {key}\n{diff}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
