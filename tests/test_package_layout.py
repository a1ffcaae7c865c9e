"""The layout's rules, checked on the source: no import cycle, every import pointing down
the pipeline's stages (folders included), small modules, one importer of ``lammps`` and
of ``click``, flags only in the CLI, nothing outside the package named
(docs/architecture.md)."""

from __future__ import annotations

import ast
import re
from collections.abc import Callable
from pathlib import Path

import pytest

from vibroseg.engine import engine_names
from vibroseg.records import AlphaStatus, FitStatus, RiseStatus, RunState, RunStatus

PACKAGE = Path(__file__).resolve().parents[1] / "vibroseg"
MAX_LINES = 500
#: a command-line flag: two dashes and a letter, not part of a longer dash run
FLAG = re.compile(r"(?<![\w-])--[a-z]")


def _modules() -> dict[str, Path]:
    """Dotted module name -> source file, for every module of the package."""
    found = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
        if parts[-1] == "__init__":
            parts = parts[:-1]
        found[".".join(parts)] = path
    return found


MODULES = _modules()


def _tree(path: Path) -> ast.Module:
    return ast.parse(path.read_text(), filename=str(path))


def _imported(node: ast.Import | ast.ImportFrom, module: str, is_package: bool) -> list[str]:
    """The absolute names an import statement imports."""
    if isinstance(node, ast.Import):
        return [alias.name for alias in node.names]
    if node.level:
        base = module.split(".")
        base = base[: len(base) - node.level + (1 if is_package else 0)]
        prefix = ".".join([*base, node.module] if node.module else base)
    else:
        prefix = node.module or ""
    submodules = [f"{prefix}.{a.name}" for a in node.names if f"{prefix}.{a.name}" in MODULES]
    # ``from pkg import submodule`` needs the submodule; any other name needs pkg itself
    names_only_submodules = len(submodules) == len(node.names)
    return submodules if names_only_submodules else [prefix, *submodules]


def _import_graph() -> dict[str, set[str]]:
    """module -> the package modules it imports at its top level (not inside
    functions or ``if TYPE_CHECKING``)."""
    graph: dict[str, set[str]] = {}
    for module, path in MODULES.items():
        is_package = path.name == "__init__.py"
        targets: set[str] = set()
        for node in _tree(path).body:
            if isinstance(node, ast.Import | ast.ImportFrom):
                targets.update(
                    name for name in _imported(node, module, is_package) if name in MODULES
                )
        targets.discard(module)
        graph[module] = targets
    return graph


def _cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One import cycle as a list of modules, or None when the graph is acyclic."""
    state: dict[str, int] = {}  # 1: on the current path, 2: done
    path: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        path.append(node)
        for nxt in sorted(graph[node]):
            if state.get(nxt) == 1:
                return [*path[path.index(nxt) :], nxt]
            if nxt not in state and (found := visit(nxt)):
                return found
        path.pop()
        state[node] = 2
        return None

    for node in sorted(graph):
        if node not in state and (found := visit(node)):
            return found
    return None


#: The stages, lowest first: a module may import its own stage's modules and any lower
#: stage's, never a later one (docs/architecture.md). A stage is a folder of the package
#: or one of the ground floor's root modules.
STAGES: tuple[tuple[str, ...], ...] = (
    ("vibroseg", "constants", "errors", "storage", "progress", "paper", "records", "stats"),
    ("scene",),
    ("rundir",),
    ("engine",),
    ("analysis",),
    ("fitting",),
    ("viz",),
    ("run",),
    ("campaign",),
    ("studies",),
    ("cli",),
    ("__main__",),
)
RANK = {unit: rank for rank, units in enumerate(STAGES) for unit in units}


def _unit(module: str) -> str:
    """The stage unit of a dotted module: its folder under the package, or its own name
    for a root module (``vibroseg`` for the package itself)."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else parts[0]


def _every_import(module: str, path: Path) -> set[str]:
    """The package modules ``module`` imports anywhere (inside functions too: a lazy
    import is still a dependency), except under ``if TYPE_CHECKING``."""
    is_package = path.name == "__init__.py"
    tree = _tree(path)
    typing_only = {
        id(n)
        for node in ast.walk(tree)
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test)
        for child in node.body
        for n in ast.walk(child)
    }
    found: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import | ast.ImportFrom) and id(node) not in typing_only:
            found.update(n for n in _imported(node, module, is_package) if n in MODULES)
    found.discard(module)
    return found


def test_every_module_has_a_stage() -> None:
    missing = sorted({_unit(m) for m in MODULES} - set(RANK))
    assert not missing, f"units with no stage in STAGES: {missing}"


def test_imports_point_down_the_stages() -> None:
    """No stage imports a later one, and two stages never import each other: the
    folder-level graph has no loop."""
    upward = sorted(
        f"{module} ({_unit(module)}) imports {target} ({_unit(target)})"
        for module, path in MODULES.items()
        for target in _every_import(module, path)
        if RANK.get(_unit(target), -1) > RANK.get(_unit(module), -1)
    )
    assert not upward, "imports up the stages:\n" + "\n".join(upward)


def test_the_stage_check_finds_an_upward_import() -> None:
    assert RANK[_unit("vibroseg.engine.lammps_driver")] < RANK[_unit("vibroseg.analysis.rise")]
    assert RANK[_unit("vibroseg.stats")] < RANK[_unit("vibroseg.fitting.alpha")]
    # the run-length rule reads the analysis' rise rule, so it sits above it, in the run stage
    assert RANK[_unit("vibroseg.run.stop_rule")] > RANK[_unit("vibroseg.analysis.rise")]


def _all_imports(path: Path) -> set[str]:
    """Top-level names of every package imported anywhere in a file."""
    names = set()
    for node in ast.walk(_tree(path)):
        if isinstance(node, ast.Import):
            names.update(alias.name.split(".")[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
            names.add(node.module.split(".")[0])
    return names


def _relative(path: Path) -> str:
    return path.relative_to(PACKAGE.parent).as_posix()


def test_the_cycle_finder_finds_a_cycle() -> None:
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert _cycle({"a": {"b"}, "b": set()}) is None


def test_no_import_cycle() -> None:
    cycle = _cycle(_import_graph())
    assert cycle is None, "import cycle: " + " -> ".join(cycle or [])


def test_no_module_over_500_lines() -> None:
    long = {
        _relative(p): n
        for p in MODULES.values()
        if (n := len(p.read_text().splitlines())) > MAX_LINES
    }
    assert not long, f"modules over {MAX_LINES} lines: {long}"


@pytest.mark.parametrize(
    ("package", "allowed"),
    [("lammps", "vibroseg/engine/lammps.py"), ("click", "vibroseg/cli/")],
)
def test_one_home_for_lammps_and_click(package: str, allowed: str) -> None:
    importers = [
        _relative(p)
        for p in MODULES.values()
        if package in _all_imports(p) and not _relative(p).startswith(allowed)
    ]
    assert not importers, f"only {allowed} may import {package}; also: {importers}"


def _string_constants(tree: ast.Module) -> list[ast.Constant]:
    """Every string literal of a module except docstrings."""
    docstrings = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Module | ast.ClassDef | ast.FunctionDef | ast.AsyncFunctionDef):
            body = node.body
            if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant):
                docstrings.add(id(body[0].value))
    return [
        node
        for node in ast.walk(tree)
        if isinstance(node, ast.Constant)
        and isinstance(node.value, str)
        and id(node) not in docstrings
    ]


def _literals_outside(home: str, find: Callable[[ast.Module], list[ast.Constant]]) -> list[str]:
    """``file:line: 'literal'`` for every string constant ``find`` picks out of a module
    that is not under the package ``home`` (a dotted prefix)."""
    return [
        f"{_relative(path)}:{node.lineno}: {node.value!r}"
        for module, path in MODULES.items()
        if not module.startswith(home)
        for node in find(_tree(path))
    ]


def test_flags_only_in_the_cli() -> None:
    """Library messages name Python parameters; the CLI names the flags (its FLAGS
    table). Single-dash engine arguments such as LAMMPS' ``-screen`` are not flags."""
    found = _literals_outside(
        "vibroseg.cli", lambda tree: [n for n in _string_constants(tree) if FLAG.search(n.value)]
    )
    assert not found, "command-line flags outside vibroseg/cli/:\n" + "\n".join(found)


#: The committed scripts outside the package: they run from a fresh clone, so none names a
#: path of one machine, and none edits sys.path (a script's own folder is on it already)
SCRIPT_DIRS = ("scripts", "bench", "docs")
MACHINE_PATH = re.compile(r"(?<![\w.])/work/|(?<![\w.])/tmp/|sys\.path\.(?:insert|append)")


def _committed_scripts() -> list[Path]:
    """Every Python and shell script under scripts/, bench/ and docs/."""
    root = PACKAGE.parent
    return sorted(
        p for d in SCRIPT_DIRS for p in (root / d).rglob("*") if p.suffix in (".py", ".sh")
    )


def test_no_script_names_a_machine_path() -> None:
    scripts = _committed_scripts()
    found = [
        f"{_relative(path)}:{n}: {line.strip()}"
        for path in scripts
        for n, line in enumerate(path.read_text().splitlines(), 1)
        if MACHINE_PATH.search(line)
    ]
    assert len(scripts) >= 20, "too few scripts found: the check would pass vacuously"
    assert not found, "machine paths or sys.path edits in scripts:\n" + "\n".join(found)


def test_the_machine_path_check_finds_one() -> None:
    bad = ['ROOT = Path("/work/runs/k6x16")', 'default="/tmp/out"', "sys.path.insert(0, here)"]
    assert all(MACHINE_PATH.search(line) for line in bad)
    assert not MACHINE_PATH.search("tempfile.mkdtemp()  # docs/results/work/ is not /work")


def test_nothing_names_a_path_outside_the_package() -> None:
    found = [
        _relative(path)
        for path in sorted(PACKAGE.rglob("*"))
        if path.is_file()
        and path.suffix != ".pyc"
        and re.search(r"\.\./shared|(?<![\w-])shared/", path.read_text(errors="replace"))
    ]
    assert not found, f"files naming ../shared or shared/: {found}"


def _engine_names_in(tree: ast.Module) -> list[ast.Constant]:
    """The string literals (docstrings excepted) that spell a registered engine's name
    as a word: ``"lammps"``, ``"needs the lammps engine"``; not the file formats
    ``"lammps-dump"`` or ``".lammpstrj"``, nor the product's name in prose (``LAMMPS``)."""
    names = "|".join(re.escape(n) for n in engine_names())
    word = re.compile(rf"(?<![\w.-])({names})(?![\w-])")
    return [node for node in _string_constants(tree) if word.search(node.value)]


def test_the_engine_name_check_finds_a_name() -> None:
    found = _engine_names_in(ast.parse('a = "lammps"\nb = f"needs the liggghts engine, not {a}"\n'))
    assert [n.value for n in found] == ["lammps", "needs the liggghts engine, not "]
    assert not _engine_names_in(ast.parse('f = ("lammps-dump", "x.lammpstrj", "LAMMPS")'))
    assert not _engine_names_in(ast.parse('def f():\n    """Runs on lammps."""\n'))


def test_engine_names_only_in_the_engine_package() -> None:
    """Outside vibroseg/engine/ an engine is known by what it can do (its
    ``capabilities``) and named only through the registry (``engine_names``,
    ``DEFAULT_ENGINE``, ``Engine.name``, ``Engine.title``): no string spells one."""
    found = _literals_outside("vibroseg.engine", _engine_names_in)
    assert not found, "engine names outside vibroseg/engine/:\n" + "\n".join(found)


#: Every status value the package writes (vibroseg.records): run, rise, alpha and fit
#: statuses and the sweep's run states.
STATUS_VALUES = frozenset(
    m.value for kind in (RunStatus, RiseStatus, AlphaStatus, RunState, FitStatus) for m in kind
)
#: A name that holds a status: ``status``, ``rise_status``, ``state``, ``STATUSES``...
STATUS_NAME = re.compile(r"(status|state)(es|s)?$", re.IGNORECASE)


def _name_of(node: ast.AST) -> str:
    """The name a target or key stands for: ``x``, ``obj.x``, ``row["x"]`` -> ``x``."""
    if isinstance(node, ast.Name):
        return node.id
    if isinstance(node, ast.Attribute):
        return node.attr
    if isinstance(node, ast.Subscript) and isinstance(node.slice, ast.Constant):
        return str(node.slice.value)
    if isinstance(node, ast.Constant) and isinstance(node.value, str):
        return node.value
    return ""


def _status_literals(tree: ast.Module) -> list[ast.Constant]:
    """String constants holding a status value where a status is meant: compared (alone
    or in a tuple, list or set), passed as ``status=`` or ``*_state=``, stored under or
    assigned to a status name, or returned by a function named for a status or state.
    Other strings that happen to spell a status word (a command ``run``, a column header
    ``complete``, a dict key ``running``) are not statuses."""
    found: list[ast.Constant] = []

    def take(node: ast.AST | None) -> None:
        items = node.elts if isinstance(node, ast.Tuple | ast.List | ast.Set) else [node]
        for item in items:
            if isinstance(item, ast.IfExp):
                take(item.body)
                take(item.orelse)
            elif isinstance(item, ast.Constant) and item.value in STATUS_VALUES:
                found.append(item)

    for node in ast.walk(tree):
        if isinstance(node, ast.Compare):
            for operand in (node.left, *node.comparators):
                take(operand)
        elif isinstance(node, ast.keyword) and node.arg and STATUS_NAME.search(node.arg):
            take(node.value)
        elif isinstance(node, ast.Dict):
            for key, value in zip(node.keys, node.values, strict=True):
                if key is not None and STATUS_NAME.search(_name_of(key)):
                    take(value)
        elif isinstance(node, ast.Assign | ast.AnnAssign):
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            if any(STATUS_NAME.search(_name_of(t)) for t in targets):
                take(node.value)
        elif isinstance(node, ast.FunctionDef) and STATUS_NAME.search(node.name):
            for sub in ast.walk(node):
                if isinstance(sub, ast.Return):
                    take(sub.value)
    return found


def test_the_status_check_finds_a_literal() -> None:
    source = (
        'if rise["status"] == "rose": pass\n'
        'row.update(alpha_status="not_analysed")\n'
        'meta = {"status": "missing"}\n'
        'LISTED_STATUSES = ("complete", "failed")\n'
        'def run_state(p):\n    return "done" if p else "run"\n'
        'x = s in ("rose", "rise_not_significant")\n'
        # not statuses: a command name, a header, a dict key, a reason
        'COMMANDS = {"run": 1}\nheader = ["runs", "complete"]\nout = {"reason": "interrupted"}\n'
    )
    got = sorted(c.value for c in _status_literals(ast.parse(source)))
    assert got == sorted(["rose", "not_analysed", "missing", "complete", "failed", "done",
                          "run", "rose", "rise_not_significant"])  # fmt: skip


def test_statuses_only_in_records() -> None:
    """Every status is the member of its enum (vibroseg.records), never a literal
    string elsewhere in the package."""
    found = _literals_outside("vibroseg.records", _status_literals)
    assert not found, "status literals outside vibroseg/records/:\n" + "\n".join(found)
