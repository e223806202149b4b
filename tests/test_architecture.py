"""The package's shape (docs/architecture.md): the layers contract, no import circle, modules of
a readable size, no history in the code, one version number."""
import ast
import os
import re
import shutil
import subprocess
import sys

import pytest
import tomllib

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PACKAGE = os.path.join(ROOT, "solver")
MAX_LINES = 450
# the modules allowed past MAX_LINES: the equations and the kernels that must stay together
LONG_MODULES = {
    # the pair-loop equations (loop A, shifting, loop B) with their row layout: one file, so that
    # each term can be read beside the others it is fused with
    "solver/sph/rates.py",
}


def _modules():
    for dirpath, _, files in os.walk(PACKAGE):
        for f in files:
            if f.endswith(".py"):
                yield os.path.join(dirpath, f)


def test_lint_imports_keeps_the_layers_contract():
    exe = shutil.which("lint-imports") or os.path.join(os.path.dirname(sys.executable), "lint-imports")
    if not os.path.exists(exe):
        pytest.fail("lint-imports not installed: pip install -e '.[test]'")
    r = subprocess.run([exe], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0 and "0 broken" in r.stdout, r.stdout[-3000:] + r.stderr[-2000:]


# what starts a run: no module of solver/post imports these (the import-linter contract "post
# reads runs, never starts one" covers the package's modules, directly or not; this adds the
# standard library's subprocess, which it does not see)
STARTS_A_RUN = ("subprocess", "multiprocessing", "solver.runtime.simulation",
                "solver.runtime.batch", "solver.decay_sweep")


def _imported_names(path):
    """Every module an ``import`` or ``from ... import`` of the file names (lazy ones too)."""
    with open(path, encoding="utf-8") as fh:
        tree = ast.parse(fh.read(), path)
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            yield from (a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
            yield node.module
            yield from (f"{node.module}.{a.name}" for a in node.names)


def test_post_never_starts_a_run():
    hits = []
    for p in _modules():
        if os.sep + os.path.join("solver", "post") + os.sep not in p:
            continue
        for name in _imported_names(p):
            if any(name == m or name.startswith(m + ".") for m in STARTS_A_RUN):
                hits.append(f"{os.path.relpath(p, ROOT)}: imports {name}")
    assert not hits, "\n".join(hits)


def test_the_campaign_schema_gives_the_package_defaults():
    """The campaign schema (Snakemake's) repeats the defaults the package owns: the analysis keys
    (solver/post/defaults.py) and the seed paper's tank, depth and forcing (solver/case/raw.py)."""
    import yaml

    from solver.case.raw import PAPER_FILL_HEIGHT, PAPER_FORCING, PAPER_TANK
    from solver.post.defaults import ANALYSIS_DEFAULTS
    schema = os.path.join(ROOT, "workflow", "schemas", "config.schema.yaml")
    with open(schema, encoding="utf-8") as fh:
        top = yaml.safe_load(fh)["properties"]
    analysis = top["analysis"]
    for key, value in ANALYSIS_DEFAULTS.items():
        assert analysis["properties"][key]["default"] == value, key
        assert analysis["default"][key] == value, key
    assert top["tank"]["default"] == PAPER_TANK
    assert top["fill_height"]["default"] == PAPER_FILL_HEIGHT
    assert top["forcing"]["default"] == PAPER_FORCING


def test_no_import_circle():
    grimp = pytest.importorskip("grimp")
    graph = grimp.build_graph("solver", include_external_packages=False)
    mods = sorted(graph.modules)
    # Tarjan's strongly connected components over "imports" (lazy imports inside functions count)
    index, low, stack, on, cycles = {}, {}, [], set(), []
    sys.setrecursionlimit(10000)

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in graph.find_modules_directly_imported_by(v):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                cycles.append(sorted(comp))

    for m in mods:
        if m not in index:
            visit(m)
    assert not cycles, f"import circles: {cycles}"


def test_modules_are_of_a_readable_size():
    long = {}
    for p in _modules():
        rel = os.path.relpath(p, ROOT)
        with open(p) as fh:
            n = sum(1 for _ in fh)
        if n > MAX_LINES and rel not in LONG_MODULES:
            long[rel] = n
    assert not long, f"modules over {MAX_LINES} lines (split them, or name them in LONG_MODULES with the reason): {long}"


def test_no_code_line_names_an_issue():
    pat = re.compile(r"\bissues?\s*#?\d+", re.I)
    hits = []
    extra = [os.path.join(ROOT, "Snakefile")]
    for folder, ends in (("workflow", (".smk", ".py", ".yaml")), ("config", (".yaml",)),
                         ("benchmarks", (".py", ".sh")), ("docs", (".md",))):
        for dirpath, _, files in os.walk(os.path.join(ROOT, folder)):
            extra += [os.path.join(dirpath, f) for f in files if f.endswith(ends)]
    for p in list(_modules()) + extra + [os.path.join(ROOT, "README.md")]:
        with open(p) as fh:
            for k, line in enumerate(fh, 1):
                if pat.search(line):
                    hits.append(f"{os.path.relpath(p, ROOT)}:{k}: {line.strip()}")
    assert not hits, "\n".join(hits)


def test_one_version_number():
    from solver.util.version import __version__
    with open(os.path.join(ROOT, "pyproject.toml"), "rb") as fh:
        assert tomllib.load(fh)["project"]["version"] == __version__


@pytest.mark.parametrize("old,names", [("solver.output", "read_timeseries, read_probes"),
                                       ("solver.decay", "fit_damped, viscous_linear, main")])
def test_moved_paths_still_work_with_a_deprecation_warning(old, names):
    ok = subprocess.run([sys.executable, "-c", f"from {old} import {names}"], cwd=ROOT,
                        capture_output=True, text=True, timeout=120)
    assert ok.returncode == 0 and "DeprecationWarning" in ok.stderr, ok.stderr
    strict = subprocess.run([sys.executable, "-W", "error::DeprecationWarning", "-c",
                             f"import {old}"], cwd=ROOT, capture_output=True, text=True,
                            timeout=120)
    assert strict.returncode != 0 and "moved to" in strict.stderr


def test_the_decay_command_keeps_its_name():
    """``python -m solver.post.decay`` still runs the sweep's command (solver.decay_sweep)."""
    r = subprocess.run([sys.executable, "-m", "solver.post.decay", "sweep", "--help"], cwd=ROOT,
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and "--supports" in r.stdout, r.stdout + r.stderr
