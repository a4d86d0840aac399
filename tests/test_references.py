"""The repository is self-contained: no file in it points at a file outside it, the
documentation's pages link only to what the documentation holds (the site is built with
``mkdocs --strict``, where a link outside ``docs/`` fails the build), and the docstrings and
comments of the code name only modules, classes and functions that exist."""

import ast
import importlib
import inspect
import io
import os
import re
import subprocess
import tokenize
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
DOCS = ROOT / "docs"

# Files outside the repository that text must not point at. Built from pieces, so that this
# file does not name them itself (it is checked like every other one).
OUTSIDE = tuple("".join(parts) for parts in (("MODEL", ".md"), ("..", "/shared"), ("shared", "/NOTES"),
                                             ("seed", "/000")))

SKIP_DIRS = {".git", ".venv", "venv", "build", "dist", "site", "__pycache__", ".pytest_cache", "node_modules",
             "taichi-lube-out"}
"""Folders the walk skips when git is not available (environments, build outputs, caches)."""


def repository_files():
    """The repository's files: ``git ls-files`` from the root (the tracked files and the new ones
    git does not ignore, which the next commit may add), or, without git (an unpacked source
    archive), every file under the root outside ``SKIP_DIRS`` and ``*.egg-info``."""
    try:
        out = subprocess.run(["git", "-C", str(ROOT), "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
                             capture_output=True, check=True, timeout=60).stdout
        files = [ROOT / name for name in out.decode("utf-8", "surrogateescape").split("\0") if name]
        if files:
            return files
    except (OSError, subprocess.SubprocessError):
        pass
    files = []
    for folder, dirs, names in os.walk(ROOT):
        dirs[:] = [d for d in dirs if d not in SKIP_DIRS and not d.endswith(".egg-info")]
        files.extend(Path(folder) / n for n in names)
    return files


def text_of(path):
    """The file's text, or None for a binary file, a link or a file that is gone."""
    if path.is_symlink() or not path.is_file():
        return None     # a link's target is checked as itself where it is in the repository
    data = path.read_bytes()
    if b"\0" in data[:8192]:
        return None
    return data.decode("utf-8", "replace")


def test_no_file_points_outside_the_repository():
    files = repository_files()
    assert files, f"no files found under {ROOT}"
    found = []
    for path in files:
        text = text_of(path)
        if text is None:
            continue
        for n, line in enumerate(text.splitlines(), 1):
            for pattern in OUTSIDE:
                if pattern in line:
                    found.append(f"{path.relative_to(ROOT)}:{n}: {pattern!r}: {line.strip()[:120]}")
    assert not found, "files that point outside the repository:\n" + "\n".join(found)


FENCE = re.compile(r"^(```|~~~).*?^\1[^\n]*$", re.M | re.S)
CODE_SPAN = re.compile(r"(`+)(?:(?!\1).)+?\1", re.S)
INLINE_LINK = re.compile(r"\]\(\s*<?([^)\s>]*)>?(?:\s+(?:\"[^\"]*\"|'[^']*'))?\s*\)")
REFERENCE_LINK = re.compile(r"^\s{0,3}\[[^\]]+\]:\s*<?(\S+?)>?(?:\s|$)", re.M)
EXTERNAL = re.compile(r"^[a-zA-Z][a-zA-Z0-9+.-]*:")        # http:, https:, mailto:, ...


def doc_links(text):
    """The link targets of a Markdown page, outside code (fenced blocks and code spans)."""
    text = CODE_SPAN.sub("", FENCE.sub("", text))
    return INLINE_LINK.findall(text) + REFERENCE_LINK.findall(text)


def test_doc_links_stay_in_the_docs():
    pages = sorted(DOCS.rglob("*.md"))
    assert pages, f"no pages under {DOCS}"
    bad = []
    for page in pages:
        for target in doc_links(page.read_text(encoding="utf-8")):
            if not target or target.startswith("#") or EXTERNAL.match(target):
                continue
            path = target.split("#", 1)[0].split("?", 1)[0]
            if path.startswith("/"):
                bad.append(f"{page.relative_to(ROOT)}: {target}: an absolute path")
                continue
            resolved = (page.parent / path).resolve()
            if DOCS.resolve() not in resolved.parents:
                bad.append(f"{page.relative_to(ROOT)}: {target}: outside docs/ (write a code span)")
            elif not resolved.exists():
                bad.append(f"{page.relative_to(ROOT)}: {target}: no such file in docs/")
    assert not bad, "links that leave the documentation or lead nowhere:\n" + "\n".join(bad)


def test_the_link_reader_finds_links():
    # the reader itself: links in prose count, links in code do not
    text = ("See [model, eq. 10](model.md#4) and [x][r] and ![img](img/a.png 'title').\n\n"
            "[r]: ../README.md\n\n```\n[not](a.md)\n```\nand `[not](b.md)`.\n")
    assert sorted(doc_links(text)) == ["../README.md", "img/a.png", "model.md#4"]


# --------------------------------------------------------------------------- names in the code's prose
PACKAGES = ("taichi_lube", "viz")
DOTTED = re.compile(r"(?<![\w./-])(?:taichi_lube|viz)(?:\.[A-Za-z_]\w*)+")
ROLE = re.compile(r":(?:class|func|meth|mod|attr|data|exc|obj):`~?(\.?[A-Za-z_][\w.]*)`")


def package_modules():
    """{dotted module name: path} of the Python files of ``PACKAGES`` in the checkout."""
    out = {}
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            name = ".".join(path.relative_to(ROOT).with_suffix("").parts)
            out[name.removesuffix(".__init__")] = path
    return out


def prose(source):
    """``[(line, text)]``: the comments and the docstrings' lines of a Python source (a string
    statement in any body: module, class, function, and the attribute docstrings after an
    assignment)."""
    out = [(t.start[0], t.string) for t in tokenize.generate_tokens(io.StringIO(source).readline)
           if t.type == tokenize.COMMENT]
    for node in ast.walk(ast.parse(source)):
        body = getattr(node, "body", None)
        for stmt in body if isinstance(body, list) else ():
            if isinstance(stmt, ast.Expr) and isinstance(stmt.value, ast.Constant) and isinstance(stmt.value.value, str):
                out.extend((stmt.lineno + k, text) for k, text in enumerate(stmt.value.value.splitlines()))
    return out


def resolve(name, modules):
    """The object ``name`` (``pkg.module.attr...``) names: its longest prefix that is a module of
    the packages, imported, then attributes; LookupError where none is or an attribute is missing."""
    parts = name.split(".")
    for k in range(len(parts), 0, -1):
        if ".".join(parts[:k]) in modules:
            obj = importlib.import_module(".".join(parts[:k]))
            for a in parts[k:]:
                if not hasattr(obj, a):
                    raise LookupError(f"{'.'.join(parts[:k])} has no {'.'.join(parts[k:])}")
                obj = getattr(obj, a)
            return obj
    raise LookupError(f"no module {parts[0]!r} of {PACKAGES}")


def resolve_role(target, module, modules):
    """A Sphinx role's target written in ``module``: absolute, relative (``.problem.FilmProblem``:
    from the module's package), or a name of the module (``Class.method``; a bare method or
    attribute name of one of its classes; a name its package exports)."""
    if target.split(".")[0] in PACKAGES:
        return resolve(target, modules)
    package = module if modules[module].name == "__init__.py" else module.rsplit(".", 1)[0]
    here = [f"{module}.{target.lstrip('.')}", f"{package}.{target.lstrip('.')}"]
    for name in here:
        try:
            return resolve(name, modules)
        except LookupError:
            pass
    mod = importlib.import_module(module)
    for _, cls in inspect.getmembers(mod, inspect.isclass):
        if cls.__module__ == module and hasattr(cls, target):
            return getattr(cls, target)
    raise LookupError(f"not {' nor '.join(here)}, nor an attribute of a class of {module}")


def unresolved_names():
    modules = package_modules()
    bad = []
    for module, path in modules.items():
        for line, text in prose(path.read_text(encoding="utf-8")):
            for target in ROLE.findall(text):
                try:
                    resolve_role(target, module, modules)
                except LookupError as e:
                    bad.append(f"{path.relative_to(ROOT)}:{line}: {target}: {e}")
            for name in DOTTED.findall(ROLE.sub("", text)):
                try:
                    resolve(name, modules)
                except LookupError as e:
                    bad.append(f"{path.relative_to(ROOT)}:{line}: {name}: {e}")
    return bad


def test_the_code_names_only_what_exists():
    """Every ``taichi_lube.x.y`` (and ``viz.x``) in a docstring or a comment, and every
    ``:class:``/``:func:``/``:meth:``/``:mod:`` target, imports: a module renamed or moved leaves
    no stale name in the prose about it."""
    bad = unresolved_names()
    assert not bad, "names in docstrings and comments that do not resolve:\n" + "\n".join(bad)


def test_the_name_reader_finds_names():
    # the reader itself: docstrings, attribute docstrings and comments count, code strings not
    source = ('"""Uses :class:`~taichi_lube.nowhere.Thing` and taichi_lube.film.skirt."""\n'
              "X = 1  # see taichi_lube.gone.x\n"
              '"""And :func:`missing`."""\n'
              'MESSAGE = "taichi_lube.in_code"\n')
    lines = prose(source)
    texts = [t for _, t in lines]
    assert sorted(n for n, _ in lines) == [1, 2, 3] and not any("in_code" in t for t in texts)
    modules = package_modules()
    found = [n for t in texts for n in DOTTED.findall(ROLE.sub("", t))] + [r for t in texts for r in ROLE.findall(t)]
    assert sorted(found) == ["missing", "taichi_lube.film.skirt", "taichi_lube.gone.x", "taichi_lube.nowhere.Thing"]
    assert resolve("taichi_lube.film.skirt.film_loads", modules).__name__ == "film_loads"
    for name in ("taichi_lube.gone.x", "taichi_lube.nowhere.Thing", "taichi_lube.film.skirt.gone"):
        with pytest.raises(LookupError):
            resolve(name, modules)
    assert resolve_role(".problem.FilmProblem", "taichi_lube.film.solvers", modules).__name__ == "FilmProblem"
    assert resolve_role("InfluenceSum.spectrum", "taichi_lube.solid.deformation", modules).__name__ == "spectrum"
    with pytest.raises(LookupError):
        resolve_role("missing", "taichi_lube.film.solvers", modules)
