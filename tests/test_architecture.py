"""The shape of the code, read from the source: one package, no import circle, one-way layers,
no hidden imports inside functions, one meaning per module name, and the packages that should
load without MuJoCo do (docs/design.md, "Layout")."""

from __future__ import annotations

import ast
import importlib.machinery
import json
import subprocess
import sys
import tomllib
from collections import deque
from collections.abc import Iterator
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("priamos",)
COMMANDS, CLI, MAIN = "priamos.cli.commands", "priamos.cli.main", "priamos.__main__"
# The layers under `priamos`, each with the layers it may import (besides itself and the
# package's root modules): cli -> experiments -> sim / data / learning, and data at the bottom.
LAYERS = {
    "data": (),
    "learning": ("data",),
    "sim": ("data",),
    "experiments": ("sim", "data", "learning"),
    "cli": ("experiments", "sim", "data", "learning"),
}
RUNS = "priamos.experiments.runs"  # the experiments' run plumbing, below the experiments

# Optional extras: imported where they are used, so that the package works without them.
OPTIONAL_EXTRAS = frozenset(
    {"ray", "rosbags", "stable_baselines3", "mujoco.viewer", "pyarrow", "minari"}
)
# (module, function) pairs allowed to load a module by name (`importlib.import_module`), which
# `ast` sees as a call, not an import: each a deliberate first-use load, with its reason.
ALLOWED_DYNAMIC_IMPORTS = {
    ("priamos", "__getattr__"): "PEP 562 lazy package names so that `import priamos` "
    "loads no MuJoCo",
    ("priamos.cli.main", "command_module"): "only the command named on the command line, so "
    "that `priamos --help` loads neither torch nor MuJoCo",
}


@dataclass(frozen=True)
class Statement:
    """One import statement and where it stands."""

    source: str  # the importing module
    node: ast.Import | ast.ImportFrom
    function: str | None  # qualified name of the enclosing function; None outside any
    type_checking: bool  # under `if TYPE_CHECKING:`

    def where(self) -> str:
        return f"{modules()[self.source].relative_to(ROOT)}:{self.node.lineno}"


def module_name(path: Path) -> str:
    """`priamos/sim/sonar/__init__.py` -> `priamos.sim.sonar`; `.../_kernel.c` -> `..._kernel`."""
    parts = [*path.relative_to(ROOT).parent.parts, path.name.split(".")[0]]
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


@cache
def modules() -> dict[str, Path]:
    """Every Python module of the three packages (a package's `__init__` as the package)."""
    return {module_name(p): p for pkg in PACKAGES for p in sorted((ROOT / pkg).rglob("*.py"))}


@cache
def compiled() -> frozenset[str]:
    """The C extensions, built or not (setup.py builds `dir/name.c` as the module `dir.name`)."""
    suffixes = (".c", *importlib.machinery.EXTENSION_SUFFIXES)
    files = (p for pkg in PACKAGES for p in (ROOT / pkg).rglob("*") if p.name.endswith(suffixes))
    return frozenset(map(module_name, files))


def resolve(dotted: str) -> str:
    """The longest prefix of `dotted` that is a project module; `dotted` itself if none is."""
    parts = dotted.split(".")
    for n in range(len(parts), 0, -1):
        if (prefix := ".".join(parts[:n])) in modules() or prefix in compiled():
            return prefix
    return dotted


def _from_base(source: str, node: ast.ImportFrom) -> str:
    """The absolute module a `from ... import` names, relative levels resolved."""
    if not node.level:
        return node.module or ""
    package = source if modules()[source].name == "__init__.py" else source.rpartition(".")[0]
    base = package.rsplit(".", node.level - 1)[0] if node.level > 1 else package
    return f"{base}.{node.module}" if node.module else base


def targets(statement: Statement) -> list[str]:
    """The modules a statement imports (`from pkg import sub`: the submodule `pkg.sub`)."""
    node = statement.node
    if isinstance(node, ast.Import):
        return list(dict.fromkeys(resolve(alias.name) for alias in node.names))
    base = _from_base(statement.source, node)
    subs = (f"{base}.{alias.name}" for alias in node.names)
    return list(
        dict.fromkeys(s if s in modules() or s in compiled() else resolve(base) for s in subs)
    )


def _is_type_checking(node: ast.If) -> bool:
    return getattr(node.test, "id", getattr(node.test, "attr", None)) == "TYPE_CHECKING"


def _walk(
    source: str, node: ast.AST, scope: str, function: str | None, guarded: bool
) -> Iterator[Statement]:
    """The import statements under `node`; `scope` is its qualified name, `function` the
    qualified name of the function it is in (None outside any)."""
    for child in ast.iter_child_nodes(node):
        if isinstance(child, ast.Import | ast.ImportFrom):
            yield Statement(source, child, function, guarded)
        elif isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
            qual = f"{scope}.{child.name}" if scope else child.name
            in_function = function or not isinstance(child, ast.ClassDef)
            yield from _walk(source, child, qual, qual if in_function else None, guarded)
        elif isinstance(child, ast.If) and _is_type_checking(child):
            for branch, guard in ((child.body, True), (child.orelse, guarded)):
                for stmt in branch:
                    yield from _walk(source, ast.Module([stmt], []), scope, function, guard)
        else:
            yield from _walk(source, child, scope, function, guarded)


@cache
def statements() -> tuple[Statement, ...]:
    """Every import statement of every project module, top-level or nested."""
    found: list[Statement] = []
    for name, path in modules().items():
        found.extend(_walk(name, ast.parse(path.read_bytes(), filename=str(path)), "", None, False))
    return tuple(found)


def _packages_run(source: str, target: str) -> list[str]:
    """The packages whose `__init__` importing `target` runs from `source`: its ancestors that
    are not `source`'s own (those are already running or done when `source` runs)."""
    parts = target.split(".")
    own = {".".join(source.split(".")[:n]) for n in range(1, source.count(".") + 2)}
    ancestors = (".".join(parts[:n]) for n in range(1, len(parts)))
    return [a for a in ancestors if a in modules() and a not in own]


def graph() -> dict[str, set[str]]:
    """Module -> the project modules it imports, the packages whose `__init__` that runs
    included (importing `a.b.c` runs `a.b`'s, which may import back)."""
    edges: dict[str, set[str]] = {m: set() for m in modules()}
    for s in statements():
        for t in targets(s):
            if t in modules() and t != s.source:
                edges[s.source].update([t, *_packages_run(s.source, t)])
    return edges


def strongly_connected(edges: dict[str, set[str]]) -> list[list[str]]:
    """Tarjan's algorithm, iterative; the components of more than one module."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    found: list[list[str]] = []

    def visit(node: str, work: list[tuple[str, Iterator[str]]]) -> None:
        index[node] = low[node] = len(index)
        stack.append(node)
        work.append((node, iter(sorted(edges[node]))))

    for root in sorted(edges):
        work: list[tuple[str, Iterator[str]]] = []
        if root not in index:
            visit(root, work)
        while work:
            node, children = work[-1]
            if (child := next(children, None)) is None:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[node])
                if low[node] == index[node]:
                    cut = stack.index(node)
                    component, stack[cut:] = stack[cut:], []
                    if len(component) > 1:
                        found.append(sorted(component))
            elif child not in index:
                visit(child, work)
            elif child in stack:
                low[node] = min(low[node], index[child])
    return found


def cycle_path(edges: dict[str, set[str]], component: list[str]) -> list[str]:
    """One shortest path from the component's first module back to it (breadth first)."""
    start, members = component[0], set(component)
    parent: dict[str, str | None] = {start: None}
    queue = deque([start])
    while queue:
        node = queue.popleft()
        for child in sorted(edges[node] & members):
            if child == start:
                path = [node]
                while (up := parent[path[-1]]) is not None:
                    path.append(up)
                return [*reversed(path), start]
            if child not in parent:
                parent[child] = node
                queue.append(child)
    raise AssertionError(f"no cycle through {start} in {component}")


def test_no_import_circle() -> None:
    edges = graph()
    circles = strongly_connected(edges)
    report = [
        f"{len(c)} modules: {', '.join(c)}\n    e.g. {' -> '.join(cycle_path(edges, c))}"
        for c in circles
    ]
    assert not circles, "import circles:\n  " + "\n  ".join(report)


def _under(module: str, package: str) -> bool:
    return module == package or module.startswith(package + ".")


def layer(module: str) -> str | None:
    """The layer a module belongs to (`priamos.sim.suite` -> "sim"); None for the root's own
    modules (`priamos`, `priamos.registration`), which every layer may import."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 and parts[1] in LAYERS else None


def command_of(module: str) -> str | None:
    """The subcommand a module belongs to (`priamos.cli.commands.demo.record` -> "demo");
    None for the commands' package itself. A command may be a package of its own parts."""
    rest = module.removeprefix(COMMANDS + ".")
    return None if rest == module else rest.split(".")[0]


def _layer_violation(source: str, target: str, init_lists_only: bool) -> str | None:
    """Why `source` must not import `target`, or None if it may."""
    here, there = layer(source), layer(target)
    if source == MAIN:
        return None if target == CLI else "`python -m priamos` runs the cli and nothing else"
    if there is not None and there != here and (here is None or there not in LAYERS[here]):
        return f"{here or 'the root'} must not import {there}"
    if _under(source, RUNS) and _under(target, "priamos.experiments") and not _under(target, RUNS):
        return "the run plumbing sits below the experiments it runs"
    on_top = _under(target, COMMANDS) or target == CLI
    if on_top and not _under(source, COMMANDS) and source != CLI:
        return "the commands and the cli are imported by nobody"
    if _under(source, COMMANDS) and source not in (COMMANDS, target):
        other = _under(target, COMMANDS) and command_of(target) not in (None, command_of(source))
        if target == CLI or other:
            return "a command imports no other command: share it from below instead"
        if target == COMMANDS and not init_lists_only:
            return f"{COMMANDS} imports the commands, so a command must not import it"
    return None


def test_one_way_layers() -> None:
    init_imports = [t for s in statements() if s.source == COMMANDS for t in targets(s)]
    init_lists_only = not any(_under(t, COMMANDS) and t != COMMANDS for t in init_imports)
    bad = [
        f"{s.where()}: {s.source} imports {t} ({why})"
        for s in statements()
        for t in targets(s)
        if (why := _layer_violation(s.source, t, init_lists_only))
    ]
    if not (ROOT / "priamos" / "cli" / "commands").is_dir():
        bad.append(
            "priamos/cli/commands/ does not exist: one thin module per subcommand goes there"
        )
    assert not bad, "imports against the direction of the layers:\n  " + "\n  ".join(bad)


def _allowed_in_function(s: Statement) -> bool:
    """Under TYPE_CHECKING, or of an optional extra."""
    if s.type_checking:
        return True
    node = s.node
    names = [a.name for a in node.names] if isinstance(node, ast.Import) else []
    if isinstance(node, ast.ImportFrom) and not node.level and node.module:
        names = [node.module, *(f"{node.module}.{a.name}" for a in node.names)]
    return any(n == x or n.startswith(x + ".") for n in names for x in OPTIONAL_EXTRAS)


def test_no_import_inside_functions() -> None:
    bad = [
        f"{s.where()} in {s.function}(): {ast.unparse(s.node)}"
        for s in statements()
        if s.function is not None and not _allowed_in_function(s)
    ]
    assert not bad, f"{len(bad)} imports inside functions:\n  " + "\n  ".join(bad)


# Run in a fresh interpreter: records the project frames on the stack when MuJoCo is first sought.
_CHILD = """
import importlib, json, sys, traceback
ROOT, TARGET = sys.argv[1], sys.argv[2]
first = []
class Spy:
    def find_spec(self, name, path=None, target=None):
        if name in ("mujoco", "dm_control.mujoco") and not first:
            first.append([f"{f.filename[len(ROOT) + 1:]}:{f.lineno}: {f.line}"
                          for f in traceback.extract_stack() if f.filename.startswith(ROOT)])
        return None
sys.meta_path.insert(0, Spy())
importlib.import_module(TARGET)
loaded = [m for m in ("mujoco", "dm_control.mujoco") if m in sys.modules]
print(json.dumps({"loaded": loaded, "chain": first[0] if first else []}))
"""


@pytest.mark.parametrize(
    "package",
    [
        "priamos",
        "priamos.learning",
        "priamos.data",
        "priamos.data.demos",
        "priamos.data.rosbag",
        "priamos.data.minari_io",
        "priamos.data.rerun_log",
        "priamos.sim",
    ],
)
def test_mujoco_free_imports(package: str) -> None:
    done = subprocess.run(
        [sys.executable, "-c", _CHILD, str(ROOT), package],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0, f"import {package} failed:\n{done.stderr}"
    report = json.loads(done.stdout.strip().splitlines()[-1])
    chain = "\n    -> ".join(report["chain"])
    assert not report["loaded"], f"import {package} loads {report['loaded']}, via:\n    {chain}"


def _dynamic_imports(source: str) -> Iterator[tuple[str, int]]:
    """(enclosing function or "<module>", line) of each `import_module` or `__import__` call."""

    def visit(node: ast.AST, function: str) -> Iterator[tuple[str, int]]:
        for child in ast.iter_child_nodes(node):
            inside = (
                child.name
                if isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef)
                else function
            )
            if isinstance(child, ast.Call):
                func = child.func
                name = func.attr if isinstance(func, ast.Attribute) else getattr(func, "id", "")
                if name in ("import_module", "__import__"):
                    yield inside, child.lineno
            yield from visit(child, inside)

    yield from visit(ast.parse(modules()[source].read_text()), "<module>")


def test_dynamic_imports_only_where_named() -> None:
    found = {(m, f): line for m in modules() for f, line in _dynamic_imports(m)}
    bad = [
        f"{m}:{line} in {f}()"
        for (m, f), line in found.items()
        if (m, f) not in ALLOWED_DYNAMIC_IMPORTS
    ]
    assert not bad, "modules loaded by name outside ALLOWED_DYNAMIC_IMPORTS:\n  " + "\n  ".join(bad)
    stale = sorted(set(ALLOWED_DYNAMIC_IMPORTS) - set(found))
    assert not stale, f"allowed but no longer found (remove the entry): {stale}"


# Base names that several modules share on purpose: the same role in sibling packages, each
# module's docstring naming its own package. Any other shared name is a clash.
SHARED_NAMES = {
    "config": "each experiment's settings (comparison, replication)",
    "runner": "each experiment's seeded tasks on a backend (comparison, replication, sweeps)",
    "report": "each experiment's tables and files (bench, comparison, replication, sweeps)",
    "plots": "each experiment's pictures (anatomy, replication)",
    "model": "each range sensor's physical model (sonar, laser)",
    "kernel": "each compiled kernel's Python side (the sonar scan, a period's sub-steps)",
    "_kernel": "the compiled kernels themselves, beside their Python side",
    "exporting": "each foreign format's writer (rosbag, minari_io)",
    "importing": "each foreign format's reader (rosbag, minari_io)",
}


def _commands() -> set[str]:
    """The subcommand modules (`priamos.cli.commands.apply`, ...), a command's parts included."""
    return {m for m in modules() if m.startswith(COMMANDS + ".")}


def test_each_name_means_one_thing() -> None:
    """No two modules share a base name, except SHARED_NAMES and a command named after the
    library it runs, whose docstring begins with the subcommand (`priamos apply`: ...)."""
    names: dict[str, list[str]] = {}
    for module in [*modules(), *compiled()]:
        if module.rpartition(".")[2] != "__init__" and module != "priamos":
            names.setdefault(module.rpartition(".")[2], []).append(module)
    bad = []
    for name, holders in sorted(names.items()):
        commands = [m for m in holders if m in _commands()]
        others = [m for m in holders if m not in commands]
        if len(others) > 1 and name not in SHARED_NAMES:
            bad.append(f"{name}: {', '.join(sorted(others))}")
        for command in commands if others else ():
            words = command.removeprefix(COMMANDS + ".").replace("_", "-").replace(".", " ")
            doc = ast.get_docstring(ast.parse(modules()[command].read_text())) or ""
            if not doc.startswith(f"`priamos {words}"):
                bad.append(
                    f"{command}: shares its name with {others}; its docstring must begin "
                    f"with `priamos {words}`"
                )
    unused = sorted(n for n in SHARED_NAMES if len(names.get(n, ())) < 2)
    assert not bad, "modules that share a base name:\n  " + "\n  ".join(bad)
    assert not unused, f"SHARED_NAMES no longer shared (remove them): {unused}"


def test_one_top_level_package() -> None:
    """The wheel installs `priamos` and nothing else at the top level."""
    found = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    assert found["packages"]["find"]["include"] == ["priamos*"]
    strays = sorted(
        p.name for p in ROOT.iterdir() if (p / "__init__.py").is_file() and p.name != "priamos"
    )
    assert not strays, f"top-level packages besides priamos: {strays}"
