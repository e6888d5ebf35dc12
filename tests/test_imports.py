"""No import circles in `phasejax/`: its import graph has no strongly connected component of more than one node.

The graph is read from the source with `ast`, without importing anything:

- **Nodes**: every module of the package; a package is its ``__init__.py`` (``phasejax.models`` is
  ``phasejax/models/__init__.py``); and for each package ``P`` the node ``P (on import)`` (below).
- **Edges**: every import statement wherever it stands — at module level, inside a function (a deferred
  import), under ``try`` or ``if``. Relative imports are resolved against the module's package.
  ``import a.b.c`` imports ``a.b.c``; ``from a.b import c`` imports the module ``a.b.c`` where there is one,
  otherwise the package ``a.b`` (its ``__init__``). A lazy loader counts as importing what it can load:
  ``importlib.import_module("literal", ...)``, and, in a module that calls ``import_module`` or
  ``lazy_attributes`` (phasejax/_lazy.py), every string
  constant of a module-level assignment, however deep in its value, that names a module of the package,
  as ``module`` or ``module:attribute`` (the ``_LAZY`` tables of the ``__init__`` files, the classes of
  ``phasejax.models.registry``).
  Names from outside the package are not nodes.
- **Parent packages.** Importing ``phasejax.cycles.shooting`` from outside ``phasejax.cycles`` runs
  ``phasejax/cycles/__init__.py`` first: it also counts as importing ``phasejax.cycles (on import)``, a node
  whose edges are what that ``__init__`` imports at module level, when it runs. What its functions import,
  and what its lazy table loads on first use, is not run then, and is not among those edges. From inside
  ``phasejax.cycles`` nothing is added: a module's own packages are already being initialised when it
  runs. The top package ``phasejax`` is a parent of every module, and never counted as one.
- **A package imported by name** (``import phasejax.models``, ``from ..models import X`` with ``X`` not a
  submodule) is the package with every edge of its ``__init__``, lazy ones included: whoever uses the
  package's names may use any of them.

So an ``__init__`` that imports or lazily loads its own submodules (a re-export) is no circle by itself;
it is one as soon as one of those submodules imports the package back — ``from ..models import X`` inside
``phasejax/models/foo.py`` — and such a submodule imports the module that defines ``X`` instead. And a
package may re-export, loaded on first use, a name of a layer above it that uses the package's lower
modules (``phasejax.cycles.seed_orbit``, from ``phasejax.attractors.orbits``): modules that import
``phasejax.cycles.shooting`` never run that layer, and the layer imports ``phasejax.cycles.shooting``,
never the package by name.

A deferred import that keeps ``import phasejax`` light is fine, as long as it closes no circle: a lower
layer that needs a function of a higher one gets the function moved down, not a deferred import.
"""

from __future__ import annotations

import ast
from collections import deque
from pathlib import Path

PACKAGE_ROOT = Path(__file__).resolve().parent.parent / "phasejax"


def package_modules(root: Path) -> dict[str, Path]:
    """Dotted module name -> source file, for every module of the package at `root`."""
    modules = {}
    for path in sorted(root.rglob("*.py")):
        parts = list(path.relative_to(root.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        modules[".".join(parts)] = path
    return modules


def _is_package(path: Path) -> bool:
    return path.name == "__init__.py"


def _resolve(module: str, path: Path, name: str | None, level: int) -> str | None:
    """The absolute name of `from <level dots><name> import ...` written in `module`."""
    if level == 0:
        return name
    package = module.split(".") if _is_package(path) else module.split(".")[:-1]
    if level - 1 > len(package) - 1:
        return None
    base = package[: len(package) - (level - 1)]
    return ".".join(base + ([name] if name else []))


def _imported(module: str, path: Path, modules: dict[str, Path]) -> list[tuple[str, int, bool]]:
    """(imported module of the package, line, whether it runs when `module` is imported) for every
    import of `module`, by the rules of the docstring."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    found: list[tuple[str, int, bool]] = []

    def add(name: str | None, line: int, on_import: bool) -> None:
        if name is not None and name in modules and name != module:
            found.append((name, line, on_import))

    loads_lazily = False

    def visit(node: ast.AST, on_import: bool) -> None:
        nonlocal loads_lazily
        if isinstance(node, ast.Import):
            for alias in node.names:
                add(alias.name, node.lineno, on_import)
        elif isinstance(node, ast.ImportFrom):
            base = _resolve(module, path, node.module, node.level)
            if base is not None:
                for alias in node.names:
                    submodule = f"{base}.{alias.name}"
                    add(submodule if submodule in modules else base, node.lineno, on_import)
        elif isinstance(node, ast.Call):
            func = node.func
            called = func.attr if isinstance(func, ast.Attribute) else getattr(func, "id", None)
            if called in ("import_module", "lazy_attributes"):
                loads_lazily = True
                if node.args and isinstance(node.args[0], ast.Constant) and isinstance(node.args[0].value, str):
                    add(_module_named(module, path, node.args[0].value), node.lineno, on_import)
        inside_function = isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda))
        for child in ast.iter_child_nodes(node):
            visit(child, on_import and not inside_function)

    visit(tree, True)
    if loads_lazily:  # a lazy table: loaded on first use, never when the module is imported
        for statement in tree.body:
            value = statement.value if isinstance(statement, (ast.Assign, ast.AnnAssign)) else None
            for entry in ast.walk(value) if value is not None else ():
                if isinstance(entry, ast.Constant) and isinstance(entry.value, str):
                    add(_module_named(module, path, entry.value.partition(":")[0]), entry.lineno, False)
    return found


def _module_named(module: str, path: Path, text: str) -> str | None:
    """The module `import_module(text, <the module's package>)` would load."""
    level = len(text) - len(text.lstrip("."))
    return _resolve(module, path, text[level:] or None, level)


def _packages_of(name: str) -> list[str]:
    """The packages above the module `name`, outermost first (``a.b.c``: ``a``, ``a.b``)."""
    parts = name.split(".")
    return [".".join(parts[:k]) for k in range(1, len(parts))]


ON_IMPORT = " (on import)"


def import_graph(root: Path) -> dict[str, dict[str, str]]:
    """node -> {node it imports: where (the line of the first such import, and for a parent package
    the module whose import runs it)}, over the package at `root`. The nodes are the modules and, for
    each package ``P``, ``P (on import)``: what running its ``__init__`` imports."""
    modules = package_modules(root)

    def edges(module: str, imports: list[tuple[str, int, bool]]) -> dict[str, str]:
        running = set(_packages_of(module)) | ({module} if _is_package(modules[module]) else set())
        out: dict[str, str] = {}
        for target, line, _ in imports:
            out.setdefault(target, f"line {line}")
            for package in _packages_of(target):
                if package not in running and package in modules:
                    out.setdefault(package + ON_IMPORT, f"line {line}, importing {target}")
        return out

    graph: dict[str, dict[str, str]] = {}
    for module, path in modules.items():
        imports = _imported(module, path, modules)
        graph[module] = edges(module, imports)
        if _is_package(path):
            graph[module + ON_IMPORT] = edges(module, [i for i in imports if i[2]])
    return graph


def strongly_connected_components(graph: dict[str, dict[str, str]]) -> list[list[str]]:
    """Tarjan's algorithm, iterative; components in no particular order, each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    on_stack: set[str] = set()
    stack: list[str] = []
    components: list[list[str]] = []
    counter = 0
    for start in graph:
        if start in index:
            continue
        work = [(start, iter(graph[start]))]
        index[start] = low[start] = counter
        counter += 1
        stack.append(start)
        on_stack.add(start)
        while work:
            node, successors = work[-1]
            advanced = False
            for succ in successors:
                if succ not in index:
                    index[succ] = low[succ] = counter
                    counter += 1
                    stack.append(succ)
                    on_stack.add(succ)
                    work.append((succ, iter(graph[succ])))
                    advanced = True
                    break
                if succ in on_stack:
                    low[node] = min(low[node], index[succ])
            if advanced:
                continue
            work.pop()
            if work:
                parent = work[-1][0]
                low[parent] = min(low[parent], low[node])
            if low[node] == index[node]:
                component = []
                while True:
                    member = stack.pop()
                    on_stack.discard(member)
                    component.append(member)
                    if member == node:
                        break
                components.append(sorted(component))
    return components


def one_circle(graph: dict[str, dict[str, str]], component: list[str]) -> list[str]:
    """A shortest circle through the component's first module, as the modules in order (first repeated last)."""
    members = set(component)
    start = component[0]
    came_from: dict[str, str] = {}
    queue = deque([start])
    while queue:
        node = queue.popleft()
        for succ in graph[node]:
            if succ not in members:
                continue
            if succ == start:
                path = [node]
                while path[-1] != start:
                    path.append(came_from[path[-1]])
                return [start] + path[::-1][1:] + [start]
            if succ not in came_from:
                came_from[succ] = node
                queue.append(succ)
    raise AssertionError(f"{component} is not strongly connected")


def circles(root: Path) -> list[str]:
    """One line per import circle of the package at `root`: its modules, and one circle through them
    with the line of each import."""
    graph = import_graph(root)
    found = []
    for component in strongly_connected_components(graph):
        if len(component) < 2:
            continue
        circle = one_circle(graph, component)
        steps = " -> ".join(f"{a} ({graph[a][b]})" for a, b in zip(circle, circle[1:])) + f" -> {circle[-1]}"
        found.append(f"{len(component)} nodes {component}; e.g. {steps}")
    return sorted(found)


def test_phasejax_has_no_import_circle():
    graph = import_graph(PACKAGE_ROOT)
    assert len(graph) > 50 and "phasejax.models.spec" in graph  # the walk found the package
    # the registry's classes are loaded on first use, and seen as such
    assert {"phasejax.models.barrel.rolling", "phasejax.models.barrel.fixed_rod"} <= set(
        graph["phasejax.models.registry"])
    assert set(graph["phasejax.models.barrel (on import)"]) == {"phasejax._lazy"}  # the tables run no model
    found = circles(PACKAGE_ROOT)
    assert not found, "import circles in phasejax/:\n" + "\n".join(found)


def _write(root: Path, files: dict[str, str]) -> Path:
    for name, text in files.items():
        path = root / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    return root / "pkg"


def test_the_rules_on_a_made_up_package(tmp_path):
    """Each rule of the module docstring, on a package written for it: the circles found are exactly the
    ones the rules make."""
    pkg = _write(tmp_path, {
        "pkg/__init__.py": "import importlib\n_LAZY = {'Low': '.low'}\ndef __getattr__(n):\n"
                           "    return importlib.import_module(_LAZY[n], __name__)\n",
        "pkg/low.py": "import os\nimport numpy\n",
        # a re-exporting __init__ whose submodule imports only a sibling: no circle
        "pkg/fine/__init__.py": "from .a import A\nfrom .b import B\n",
        "pkg/fine/a.py": "from .b import B\nfrom .. import low\nA = 1\n",
        "pkg/fine/b.py": "from pkg.low import x\nB = 2\n",
        # a submodule importing its package's __init__ back: a circle
        "pkg/back/__init__.py": "from .foo import F\nG = 1\n",
        "pkg/back/foo.py": "from ..back import G\nF = 2\n",
        # a circle closed only by a deferred import inside a function
        "pkg/up.py": "from .down import d\n",
        "pkg/down.py": "def d():\n    from .up import u\n    return u\n",
        # `from . import name`: a submodule counts as the submodule, not as the package
        "pkg/lone/__init__.py": "from . import one\n",
        "pkg/lone/one.py": "from . import two\n",
        "pkg/lone/two.py": "X = 1\n",
        # importing a module from outside its package runs the package's __init__: here that closes a circle
        "pkg/layer/__init__.py": "from .seed import s\n",
        "pkg/layer/shoot.py": "sh = 1\n",
        "pkg/layer/seed.py": "def s():\n    from ..top.cat import c\n    return c\n",
        "pkg/top/__init__.py": "",
        "pkg/top/cat.py": "from ..layer.shoot import sh\nc = sh\n",
        # the same, with the higher layer's name loaded on first use: no circle, unless the higher
        # layer imports the package by name
        "pkg/core/__init__.py": "import importlib\nfrom .shoot import sh\n_LAZY = {'seed': 'pkg.high.orbits'}\n"
                                "def __getattr__(n):\n    return importlib.import_module(_LAZY[n]).seed\n",
        "pkg/core/shoot.py": "sh = 1\n",
        "pkg/high/__init__.py": "",
        "pkg/high/orbits.py": "from ..core.shoot import sh\nseed = sh\n",
        "pkg/core2/__init__.py": "import importlib\n_LAZY = {'seed': 'pkg.high.by_name'}\n"
                                 "def __getattr__(n):\n    return importlib.import_module(_LAZY[n]).seed\n",
        "pkg/high/by_name.py": "from ..core2 import anything\nseed = 1\n",
        # a registry naming classes as module:attribute inside calls, loaded on first use: the class's
        # module importing the registry back closes a circle; a string naming no module adds nothing
        "pkg/reg.py": "import importlib\nTABLE = {'x': dict(cls='.made:Made', note='no.such:Thing')}\n"
                      "def build(k):\n    return importlib.import_module(TABLE[k]['cls'], __package__)\n",
        "pkg/made.py": "from .reg import TABLE\nMade = 1\n",
        # a lazy table handed to phasejax._lazy.lazy_attributes
        "pkg/shelf/__init__.py": "from phasejax._lazy import lazy_attributes\n_LAZY = {'Book': '.book'}\n"
                                 "__getattr__, __dir__ = lazy_attributes(__name__, _LAZY, globals())\n",
        "pkg/shelf/book.py": "Book = 1\n",
    })
    graph = import_graph(pkg)
    assert set(graph["pkg"]) == {"pkg.low"}  # the lazy table
    assert graph["pkg (on import)"] == {}
    assert set(graph["pkg.fine.a"]) == {"pkg.fine.b", "pkg.low"}
    assert set(graph["pkg.back.foo"]) == {"pkg.back"}
    assert set(graph["pkg.down"]) == {"pkg.up"}
    assert set(graph["pkg.lone.one"]) == {"pkg.lone.two"}
    assert graph["pkg.top.cat"] == {"pkg.layer.shoot": "line 1",
                                    "pkg.layer (on import)": "line 1, importing pkg.layer.shoot"}
    assert set(graph["pkg.layer (on import)"]) == {"pkg.layer.seed"}
    assert set(graph["pkg.layer.seed"]) == {"pkg.top.cat", "pkg.top (on import)"}
    assert set(graph["pkg.core"]) == {"pkg.core.shoot", "pkg.high.orbits", "pkg.high (on import)"}
    assert set(graph["pkg.core (on import)"]) == {"pkg.core.shoot"}
    assert set(graph["pkg.high.by_name"]) == {"pkg.core2"}
    assert graph["pkg.reg"] == {"pkg.made": "line 2"}
    assert set(graph["pkg.shelf"]) == {"pkg.shelf.book"} and graph["pkg.shelf (on import)"] == {}
    found = circles(pkg)
    assert len(found) == 5, found
    assert "['pkg.back', 'pkg.back.foo']" in found[0] and "pkg.back.foo (line 1) -> pkg.back" in found[0]
    assert "['pkg.core2', 'pkg.high.by_name']" in found[1]
    assert "['pkg.down', 'pkg.up']" in found[2]
    assert "['pkg.made', 'pkg.reg']" in found[3]
    assert found[4].startswith("3 nodes ['pkg.layer (on import)', 'pkg.layer.seed', 'pkg.top.cat']")


def test_a_long_circle_is_printed_whole(tmp_path):
    pkg = _write(tmp_path, {
        "pkg/__init__.py": "",
        "pkg/a.py": "from . import b\n",
        "pkg/b.py": "from .c import C\n",
        "pkg/c.py": "import pkg.a\nC = 1\n",
        "pkg/d.py": "from .a import x\n",  # into the circle, not on it
    })
    (line,) = circles(pkg)
    assert line.startswith("3 nodes ['pkg.a', 'pkg.b', 'pkg.c']")
    assert line.endswith("pkg.a (line 1) -> pkg.b (line 1) -> pkg.c (line 1) -> pkg.a")
