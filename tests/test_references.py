"""The repository is self-contained: no file in it points at a file outside it, and the
documentation's pages link only to what the documentation holds (the site is built with
``mkdocs --strict``, where a link outside ``docs/`` fails the build)."""

import os
import re
import subprocess
from pathlib import Path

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
