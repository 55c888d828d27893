"""Every error kinmodels raises on purpose is typed: a :class:`~kinmodels.errors.KinmodelsError`
subclass defined in ``kinmodels/errors.py``, so that a caller catches them all in one place and
the CLI tells bad input (exit 2) from a bug.

Both tests read the installed package (its folders found through the imported packages, so a
wheel is checked as it ships) and name each offending file and line.
"""

from __future__ import annotations

import ast
import builtins
import importlib
import pkgutil
import re
import unicodedata
from pathlib import Path

from kinmodels.errors import KinmodelsError

#: The importable packages whose folders hold the library's source; ``plugins/`` and
#: ``conformance/`` are folders of their own in a source tree, subfolders in a wheel.
PACKAGES = ("kinmodels", "kinmodels.plugins", "kinmodels.conformance")

#: Built-in exception classes: ``Exception`` and its subclasses. ``SystemExit``,
#: ``KeyboardInterrupt`` and ``GeneratorExit`` are signals to the interpreter, not errors.
BUILTIN_ERRORS = frozenset(
    name for name, value in vars(builtins).items()
    if isinstance(value, type) and issubclass(value, Exception))


def _source_files() -> list[tuple[str, Path]]:
    """``(shown name, path)`` of each library ``.py`` file once; the shown name starts at the
    package's folder (``kinmodels/io/chain_io.py``, ``plugins/dh.py``)."""
    seen, out = set(), []
    for package in reversed(PACKAGES):  # a wheel's kinmodels/ holds the other two: them first
        for folder in importlib.import_module(package).__path__:
            folder = Path(folder)
            for path in sorted(folder.rglob("*.py")):
                if path.resolve() in seen:
                    continue
                seen.add(path.resolve())
                out.append((path.relative_to(folder.parent).as_posix(), path))
    return sorted(out)


def _raised_name(node: ast.Raise) -> str | None:
    """The name of the class a ``raise`` names (``ValueError`` of ``raise ValueError(...)``,
    of ``raise ValueError`` and of ``raise builtins.ValueError(...)``), else ``None``."""
    exc = node.exc.func if isinstance(node.exc, ast.Call) else node.exc
    if isinstance(exc, ast.Name):
        return exc.id
    if (isinstance(exc, ast.Attribute) and isinstance(exc.value, ast.Name)
            and exc.value.id == "builtins"):
        return exc.attr
    return None


def _only_statement(function: ast.AST, node: ast.Raise) -> bool:
    """Whether ``node`` is all the body of ``function`` (a docstring aside)."""
    body = list(function.body)
    if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant) \
            and isinstance(body[0].value.value, str):
        body = body[1:]
    return body == [node]


def _allowed(name: str, function: ast.AST | None, node: ast.Raise) -> bool:
    """Built-in raises that stay built-in, because each says "a bug in the code", never "bad
    input" (a KinmodelsError there would be caught by the CLI and reported as an input error,
    exit 2, hiding the bug):

    * ``AssertionError``: a broken invariant of kinmodels' own code (an unreachable branch),
      or the verdict of a check in the pytest conformance suite, which pytest reports as a
      failed test;
    * ``NotImplementedError`` as the whole body of a method: a hook a subclass must provide
      (Python's protocol for an abstract method; reaching it is a missing override);
    * ``AttributeError`` in ``__getattr__``: Python's protocol for a missing attribute, which
      ``hasattr`` and ``getattr(obj, name, default)`` rely on, worded as Python words it for
      every other object.
    """
    if name == "AssertionError":
        return True
    is_function = isinstance(function, (ast.FunctionDef, ast.AsyncFunctionDef))
    if name == "NotImplementedError":
        return is_function and _only_statement(function, node)
    if name == "AttributeError":
        return is_function and function.name == "__getattr__"
    return False


def _builtin_raises(tree: ast.AST) -> list[tuple[int, str]]:
    """``(line, class name)`` of each ``raise`` of a built-in error not :func:`_allowed`."""
    found = []

    def visit(node, function):
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.Raise) and child.exc is not None:
                name = _raised_name(child)
                if name in BUILTIN_ERRORS and not _allowed(name, function, child):
                    found.append((child.lineno, name))
            visit(child, child if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef))
                  else function)

    visit(tree, None)
    return sorted(found)


#: A word that names a built-in error. A raise that :func:`_raised_name` reads names its class
#: as an identifier, so a file without such a word (after the NFKC normalisation Python applies
#: to identifiers) cannot hold one, and it is not parsed.
_MENTIONS_BUILTIN_ERROR = re.compile(r"\b(?:" + "|".join(sorted(BUILTIN_ERRORS)) + r")\b")


def _may_raise_builtin(text: str) -> bool:
    return _MENTIONS_BUILTIN_ERROR.search(unicodedata.normalize("NFKC", text)) is not None


def test_library_code_raises_no_builtin_error():
    texts = [(shown, path, path.read_text(encoding="utf-8")) for shown, path in _source_files()]
    offences = [f"{shown}:{line}: raise {name}"
                for shown, path, text in texts if _may_raise_builtin(text)
                for line, name in _builtin_raises(ast.parse(text, filename=str(path)))]
    assert not offences, ("raise the fitting KinmodelsError subclass of kinmodels/errors.py "
                          "(it derives from the built-in too) instead of a built-in error:\n"
                          + "\n".join(offences))


def _library_modules() -> list[str]:
    """Every module of the library, imported (``__main__`` aside: it runs the command line)."""
    names = []
    for package in PACKAGES:
        names.append(package)
        module = importlib.import_module(package)
        for info in pkgutil.walk_packages(module.__path__, prefix=f"{package}."):
            if info.name.rsplit(".", 1)[-1] != "__main__":
                names.append(info.name)
    for name in names:
        importlib.import_module(name)
    return names


def _subclasses(cls: type) -> set[type]:
    out = set()
    for sub in cls.__subclasses__():
        out |= {sub} | _subclasses(sub)
    return out


def test_every_kinmodels_error_is_defined_in_errors_py():
    modules = set(_library_modules())
    elsewhere = sorted(f"{cls.__module__}.{cls.__qualname__}"
                       for cls in _subclasses(KinmodelsError)
                       if cls.__module__ in modules and cls.__module__ != "kinmodels.errors")
    assert not elsewhere, ("define error classes in kinmodels/errors.py (and import them where "
                           "they are raised): " + ", ".join(elsewhere))


def test_the_walk_sees_the_whole_library():
    """The checks above read every part of the package, the mapped-in folders included."""
    shown = {name for name, _ in _source_files()}
    for expected in ("kinmodels/errors.py", "kinmodels/io/chain_io.py", "plugins/dh.py",
                     "conformance/pool.py"):
        assert expected in shown
    code = "def f():\n    raise ValueError('x')\n\ndef g():\n    raise NotImplementedError\n"
    assert _builtin_raises(ast.parse(code)) == [(2, "ValueError")]
    # the files left unparsed are those that cannot name a built-in error
    assert _may_raise_builtin(code) and _may_raise_builtin("raise builtins.\uff36alueError\n")
    assert not _may_raise_builtin("raise ValueErrorish('x')  # KinmodelsError\n")


def test_a_name_in_another_case_is_suggested():
    """`--robot UR10` had no "did you mean", although `ur100` and `pumma` did."""
    from kinmodels.errors import UnknownRobotError

    assert "did you mean 'ur10'?" in str(UnknownRobotError("UR10", ["ur10", "ur5", "z1"]))
