"""The package's own shape: its imports run down the layers once (no cycle, none back up into
a package's ``__init__.py`` from inside it), and no function is over ``LONG`` lines, nor a
kernel over ``WIDE`` arguments, unless a comment right above it says why (``# long: ...``,
``# arguments: ...``).  Read from the source by ``ast``: nothing is imported."""

import ast
import sys
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent.parent / "lbbc_taichi"
#: Lines a function's body may take, its docstring apart ("about 60").
LONG = 65
#: Arguments a kernel may take.
WIDE = 8


def _modules():
    """``{dotted name: path}`` of every module of the package (a package by its ``__init__``)."""
    out = {}
    for path in PACKAGE.rglob("*.py"):
        parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def _imports(mods):
    """``{module: {modules it imports}}``, inside the package, function-level imports too."""
    edges = {}
    for name, path in mods.items():
        package = name if path.name == "__init__.py" else name.rpartition(".")[0]
        found = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom):
                if node.level:
                    base = package.split(".")[:len(package.split(".")) - node.level + 1]
                    target = ".".join(base + ([node.module] if node.module else []))
                else:
                    target = node.module or ""
                for alias in node.names:
                    sub = f"{target}.{alias.name}"
                    found.add(sub if sub in mods else target)
            elif isinstance(node, ast.Import):
                found |= {alias.name for alias in node.names}
        edges[name] = {m for m in found if m in mods and m != name}
    return edges


def _cycles(edges):
    """The strongly connected components of more than one module (Tarjan's)."""
    index, low, stack, on, out, counter = {}, {}, [], set(), [], [0]
    sys.setrecursionlimit(max(sys.getrecursionlimit(), 10 * len(edges)))

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in edges[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            part = []
            while True:
                w = stack.pop()
                on.discard(w)
                part.append(w)
                if w == v:
                    break
            if len(part) > 1:
                out.append(sorted(part))

    for v in edges:
        if v not in index:
            visit(v)
    return out


def test_the_imports_have_no_cycle():
    assert _cycles(_imports(_modules())) == []


def test_no_module_imports_its_own_packages_init():
    mods = _modules()
    up = [(m, x) for m, targets in _imports(mods).items() for x in targets
          if mods[x].name == "__init__.py" and m.startswith(x + ".")]
    assert up == []


def test_the_checks_find_a_cycle_and_an_import_back_up(tmp_path):
    """The two checks above can fail: on a made-up package with both faults."""
    pkg = tmp_path / "pkg"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "__init__.py").write_text("VERSION = 1\n")
    (pkg / "a.py").write_text("from . import b\n")
    (pkg / "b.py").write_text("def f():\n    from .a import g\n")
    (pkg / "sub" / "__init__.py").write_text("")
    (pkg / "sub" / "c.py").write_text("from .. import VERSION\n")
    global PACKAGE
    keep, PACKAGE = PACKAGE, pkg
    try:
        mods = _modules()
        edges = _imports(mods)
    finally:
        PACKAGE = keep
    assert _cycles(edges) == [["pkg.a", "pkg.b"]]
    assert "pkg" in edges["pkg.sub.c"]


def _said(lines, node, tag):
    """Whether a ``# tag: why`` comment stands in the lines right above ``node``'s
    decorators (comment lines only, up to the first other line)."""
    first = min([node.lineno] + [d.lineno for d in node.decorator_list]) - 2
    while first >= 0 and lines[first].strip().startswith("#"):
        if lines[first].strip().lower().startswith(f"# {tag}:"):
            return True
        first -= 1
    return False


def _body_lines(node):
    """A function's lines, its docstring apart."""
    n = node.end_lineno - node.lineno + 1
    first = node.body[0]
    if isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant) \
            and isinstance(first.value.value, str):
        n -= first.end_lineno - first.lineno + 1
    return n


def _oversized():
    long, wide = [], []
    for path in sorted(PACKAGE.rglob("*.py")):
        text = path.read_text()
        lines = text.splitlines()
        for node in ast.walk(ast.parse(text)):
            if not isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                continue
            where = f"{path.relative_to(PACKAGE.parent)}:{node.lineno} {node.name}"
            if _body_lines(node) > LONG and not _said(lines, node, "long"):
                long.append(where)
            kernel = any("kernel" in ast.unparse(d) for d in node.decorator_list)
            if kernel and len(node.args.args) > WIDE and not _said(lines, node, "arguments"):
                wide.append(where)
    return long, wide


def test_no_function_is_long_nor_a_kernel_wide_without_saying_why():
    long, wide = _oversized()
    assert long == [], f"over {LONG} lines without a '# long: why' comment"
    assert wide == [], f"kernels of over {WIDE} arguments without an '# arguments: why' comment"
