"""Sizes a reader can hold, and imports one can see, in the product code (yade_scripts/,
postprocess/, emt/; not tests/ or benchmarks/):

* no module over :data:`MAX_MODULE_LINES` lines, no function or method over
  :data:`MAX_FUNCTION_LINES` (``def`` to its last line, docstring included, decorators not);
* no edit of ``sys.path`` but the one of :data:`SYS_PATH_EDITS` (YADE's own folder);
* every import at a module's top, but the few of :data:`LAZY_IMPORTS`, each with its reason.

:data:`PENDING` lists what breaks these rules in modules others are editing now: fixed there, and
then taken out of this list (an entry that no longer breaks a rule fails the test).
"""
import ast
import glob
import os

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PRODUCT = ("yade_scripts", "postprocess", "emt")
MAX_MODULE_LINES = 600
MAX_FUNCTION_LINES = 80

#: imports that stay inside a function: (module file, function) -> (modules imported, why)
LAZY_IMPORTS = {
    ("yade_scripts/core/yadeenv.py", "import_yade"):
        (("yade",), "the one YADE import: only after its Debian folder is on sys.path, and a few seconds "
                    "that every command which refuses its parameters or only reads products must not pay"),
    ("postprocess/figures/style.py", "pyplot"):
        (("matplotlib.pyplot",), "1.2 s, only to draw: a figure module is also imported to write or read "
                                 "its table (make paper-tables), which draws nothing"),
    ("yade_scripts/stages/triaxial/stage.py", "warm_up_detector"):
        (("scipy.ndimage", "scipy.signal"), "the plateau detector's scipy, loaded before the shear's PyRunner "
                                            "rather than at every import of the package (1.1-1.5 s)"),
    ("postprocess/yieldpoint/onset.py", "pelt_onset"):
        (("ruptures",), "an optional package: every other method works without it"),
    ("postprocess/locus_stats.py", "_wls"):
        (("statsmodels.api",), "1.7 s for one fit's weighted least squares, which most loci commands never run"),
}

#: edits of sys.path that stay: (module file, function) -> why
SYS_PATH_EDITS = {
    ("yade_scripts/core/yadeenv.py", "import_yade"):
        "Debian installs YADE's package outside every site-packages, beside modules of its own (gts) that "
        "it imports as top-level ones: its folder must be on sys.path",
}

#: the rules' violations in modules being edited elsewhere now: (rule, module file, function or "")
PENDING = set()


def product_files(root=ROOT):
    """The product modules under ``root``, as paths relative to it (sorted)."""
    return sorted(os.path.relpath(p, root) for pkg in PRODUCT
                  for p in glob.glob(os.path.join(root, pkg, "**", "*.py"), recursive=True))


def functions(tree):
    """``(qualified name, node)`` of every function and method of a module, nested ones too."""
    out = []

    def visit(node, prefix):
        for child in ast.iter_child_nodes(node):
            if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef)):
                out.append((prefix + child.name, child))
                visit(child, prefix + child.name + ".")
            elif isinstance(child, ast.ClassDef):
                visit(child, prefix + child.name + ".")
            else:
                visit(child, prefix)
    visit(tree, "")
    return out


def imported(node):
    """The modules an ``import`` statement names (``from a import b``: ``a``)."""
    if isinstance(node, ast.Import):
        return tuple(a.name for a in node.names)
    return ("." * node.level + (node.module or ""),)


def is_sys_path(node):
    """``sys.path`` itself or an item or slice of it."""
    if isinstance(node, ast.Subscript):
        node = node.value
    return (isinstance(node, ast.Attribute) and node.attr == "path" and isinstance(node.value, ast.Name)
            and node.value.id == "sys")


def sys_path_edits(tree):
    """Line numbers of the statements that change ``sys.path`` (a method call, an assignment)."""
    lines = []
    for node in ast.walk(tree):
        if (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) and is_sys_path(node.func.value)
                and node.func.attr in ("insert", "append", "extend", "remove", "pop", "clear", "__setitem__")):
            lines.append(node.lineno)
        elif isinstance(node, (ast.Assign, ast.AugAssign, ast.AnnAssign)):
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            if any(is_sys_path(t) for t in targets):
                lines.append(node.lineno)
    return lines


def violations(root=ROOT):
    """``{(rule, module file, function or ""): what}`` of every file of the product code under ``root``."""
    out = {}
    for rel in product_files(root):
        with open(os.path.join(root, rel)) as fh:
            text = fh.read()
        tree = ast.parse(text)
        n = len(text.splitlines())
        if n > MAX_MODULE_LINES:
            out[("module", rel, "")] = f"{n} lines"
        for name, fn in functions(tree):
            length = fn.end_lineno - fn.lineno + 1
            if length > MAX_FUNCTION_LINES:
                out[("function", rel, name)] = f"{length} lines (line {fn.lineno})"
            own = [node for node in ast.walk(fn) if isinstance(node, (ast.Import, ast.ImportFrom))
                   and innermost(fn, node) is fn]
            mods = tuple(m for node in own for m in imported(node))
            allowed = LAZY_IMPORTS.get((rel, name), ((), ""))[0]
            bad = [m for m in mods if m not in allowed]
            if bad:
                out[("import", rel, name)] = f"imports {', '.join(bad)} inside the function"
        for line in sys_path_edits(tree):
            where = next((name for name, fn in reversed(functions(tree)) if fn.lineno <= line <= fn.end_lineno), "")
            if (rel, where) not in SYS_PATH_EDITS:
                out[("sys.path", rel, where)] = f"changes sys.path at line {line}"
    return out


def innermost(fn, node):
    """The innermost function of ``fn`` (itself or one nested in it) that holds ``node``."""
    for child in ast.walk(fn):
        if (child is not fn and isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef))
                and child.lineno <= node.lineno <= child.end_lineno):
            return innermost(child, node)
    return fn


FOUND = violations()


def test_no_module_or_function_is_too_long():
    bad = {k: v for k, v in FOUND.items() if k[0] in ("module", "function") and k not in PENDING}
    assert not bad, "\n".join(f"{k[1]} {k[2]}: {v}" for k, v in sorted(bad.items()))


def test_imports_are_at_the_top_and_leave_sys_path_alone():
    bad = {k: v for k, v in FOUND.items() if k[0] in ("import", "sys.path") and k not in PENDING}
    assert not bad, "\n".join(f"{k[1]} {k[2]}: {v}" for k, v in sorted(bad.items()))


def test_every_exception_is_still_there():
    """The lists name only what is there: a pending violation fixed, or a lazy import hoisted,
    leaves the list (so that neither grows stale)."""
    assert sorted(k for k in PENDING if k not in FOUND) == []
    trees = {rel: ast.parse(open(os.path.join(ROOT, rel)).read()) for rel, _ in LAZY_IMPORTS}
    for (rel, name), (mods, why) in LAZY_IMPORTS.items():
        fn = dict(functions(trees[rel])).get(name)
        assert fn is not None, f"{rel} has no function {name}"
        got = {m for node in ast.walk(fn) if isinstance(node, (ast.Import, ast.ImportFrom)) for m in imported(node)}
        assert set(mods) <= got and why, (rel, name, mods, got)
    for rel, name in SYS_PATH_EDITS:
        tree = ast.parse(open(os.path.join(ROOT, rel)).read())
        fn = dict(functions(tree)).get(name)
        assert fn is not None and any(fn.lineno <= line <= fn.end_lineno for line in sys_path_edits(tree)), (rel, name)


def test_planted_violations_are_found(tmp_path):
    pkg = tmp_path / "postprocess"
    pkg.mkdir()
    body = "\n".join(f"    x{i} = {i}" for i in range(MAX_FUNCTION_LINES))
    (pkg / "long.py").write_text(f"def f():\n{body}\n\n\ndef g():\n    return 1\n" + "\n" * MAX_MODULE_LINES)
    (pkg / "lazy.py").write_text("import sys\n\n\nclass A:\n    def m(self):\n        def inner():\n"
                                 "            import json\n        return inner\n\n\n"
                                 "sys.path.insert(0, 'x')\nsys.path[:0] = ['y']\n")
    found = violations(str(tmp_path))
    assert set(found) == {("function", "postprocess/long.py", "f"), ("module", "postprocess/long.py", ""),
                          ("import", "postprocess/lazy.py", "A.m.inner"), ("sys.path", "postprocess/lazy.py", "")}
    assert found[("function", "postprocess/long.py", "f")].startswith(f"{MAX_FUNCTION_LINES + 1} lines")
