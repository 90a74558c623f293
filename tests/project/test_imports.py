"""The package's import graph: no cycles, no private name imported across modules, small
subpackage modules, and the reference (impgen/verify/reference/) imports nothing of impgen
but its own modules and refexpr.py.

Every ``import`` and ``from ... import`` in impgen's modules counts, those inside functions
too (a deferred import still ties the two modules together)."""

import ast
import functools
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[2] / "impgen"


@functools.cache  # read once per session: the tests below only read what it returns
def _modules():
    """{dotted module name: path} of every module of the package, subpackages included."""
    out = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        out[name] = path
    return out


def _imports(name, path, modules):
    """The package modules that module ``name`` imports."""
    is_package = path.name == "__init__.py"
    here = name if is_package else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names if a.name in modules}
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = here
                for _ in range(node.level - 1):
                    base = base.rpartition(".")[0]
                base = f"{base}.{node.module}" if node.module else base
            else:
                base = node.module or ""
            if base not in modules:
                continue
            subs = {f"{base}.{a.name}" for a in node.names} & set(modules)
            named = [a for a in node.names if f"{base}.{a.name}" not in modules]
            found |= subs | ({base} if named else set())
    found.discard(name)
    return found


def _cycles(graph):
    """Strongly connected components with more than one module (Tarjan)."""
    index, low, stack, on, out = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(graph[v]):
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
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


@functools.cache
def _graph():
    modules = _modules()
    return {name: _imports(name, path, modules) for name, path in modules.items()}


def test_no_import_cycles():
    assert _cycles(_graph()) == []


# The stages in the order data flows through them (docs: the README's Layout): a module
# imports only from its own stage or an earlier one. The shared concepts (errors, contracts,
# exact, version, paths) come first; checks are the numeric checks of a spec read (they
# evaluate the arm and the laws); pipeline joins spec to the written files; runtime loads
# what codegen wrote; verify, sim and analysis use the runtime beside the pipeline; cli and
# __main__ are the command lines on top. verify.reference and verify.refexpr import nothing
# (test_reference_imports_nothing_of_impgen).
STAGES = ("impgen.version", "impgen.errors", "impgen.contracts", "impgen.exact", "impgen.paths",
          "impgen.progress",
          "impgen.spec", "impgen.arm", "impgen.law", "impgen.codegen", "impgen.checks",
          "impgen.pipeline",
          "impgen.runtime", "impgen.verify", "impgen.firmware", "impgen.sim",
          "impgen.analysis", "impgen.cli", "impgen.__main__", "impgen")


def _stage(name):
    for k, stage in enumerate(STAGES):
        if name == stage or (stage != "impgen" and name.startswith(stage + ".")):
            return k
    raise AssertionError(f"{name} is in no stage of STAGES")


def test_every_module_is_in_a_stage():
    for name in _modules():
        _stage(name)


def test_no_module_imports_from_a_later_stage():
    graph = _graph()
    upward = sorted((a, b) for a, deps in graph.items() for b in deps if _stage(b) > _stage(a))
    assert upward == []


def test_the_cycle_finder_finds_cycles():
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert _cycles({"a": {"b"}, "b": set()}) == []


def test_reference_imports_nothing_of_impgen():
    """Only its own modules and its own expression interpreter, which imports nothing of
    impgen either."""
    graph = _graph()
    own = {n for n in graph if n.startswith("impgen.verify.reference")}
    assert own >= {"impgen.verify.reference", "impgen.verify.reference.laws"}
    for name in own:
        assert graph[name] <= own | {"impgen.verify.refexpr"}, (name, graph[name])
    assert graph["impgen.verify.refexpr"] == set()


def test_refstep_imports_only_the_reference():
    """The independent stateful step checks impgen's: it may build on the reference alone."""
    assert _graph()["impgen.verify.refstep"] <= {"impgen.verify.reference",
                                                 "impgen.verify.refexpr",
                                                 "impgen.verify.refobserver"}
    assert _graph()["impgen.verify.refobserver"] <= {"impgen.verify.reference"}


def test_graph_sees_deferred_and_package_imports():
    graph = _graph()
    assert "impgen.pipeline" in graph["impgen"]  # from .pipeline import check
    assert "impgen.spec.urdf" in graph["impgen.spec.read"]


def test_no_private_name_is_imported_across_modules():
    modules = _modules()
    for name, path in modules.items():
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom) and (node.level or
                                                     (node.module or "").startswith("impgen")):
                private = [a.name for a in node.names
                           if a.name.startswith("_") and not a.name.startswith("__")]
                assert not private, (name, private)


def test_modules_fit_a_screenful_of_responsibilities():
    for path in _modules().values():
        assert path.read_text(encoding="utf-8").count("\n") <= 400, path


def test_registry_lists_every_builder_once():
    """Every generated function of the registry has its builder (registered by impgen.law)
    and it builds the function of that name: the registry is the only list of them."""
    import impgen.law  # noqa: F401  (registers the builders)
    from impgen.contracts import FUNCTIONS

    for entry in FUNCTIONS:
        assert entry.build is not None, entry
        assert entry.build.__module__.startswith("impgen.law."), entry
        assert entry.build.__name__ == entry.name, entry


def test_tests_follow_the_stages():
    """tests/ has one folder per stage folder of impgen/ that has tests (and project/, the
    package as a whole: imports, README, wheel, examples), no test file at its top, and no
    test file that imports another (shared helpers live in tests/support/)."""
    tests = PACKAGE.parent / "tests"
    stages = {p.name for p in PACKAGE.iterdir() if p.is_dir() and (p / "__init__.py").exists()}
    assert not list(tests.glob("test_*.py"))
    folders = {p.parent.name for p in tests.rglob("test_*.py")}
    assert folders <= stages | {"project"}, folders - stages
    names = {p.stem for p in tests.rglob("test_*.py")}
    for path in tests.rglob("test_*.py"):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, (ast.Import, ast.ImportFrom)):
                used = [a.name for a in node.names] + [getattr(node, "module", None) or ""]
                assert not names & {u.split(".")[0] for u in used}, (path.name, used)
