"""The repository stands alone: nothing it ships points at files outside itself.

A user's clone has no sibling ``shared`` directory, so no tracked file may cite one, and every
relative link of the README and of ``docs/`` must reach a file of the repository. ``.ci/`` is the
one exception: it is the project's own CI glue, not part of the product.
"""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import pytest
from harness import REPO

# Built from parts so that this file does not cite what it forbids.
OUTSIDE = "../" + "shared"
SKIP_DIRS = {".git", ".venv", ".ci", "__pycache__", "runs", "build", "install", "log"}


def tracked_files() -> list[Path]:
    """Files under version control (``git ls-files``), or every file of the tree without git."""
    try:
        out = subprocess.run(["git", "ls-files", "-z"], cwd=REPO, capture_output=True,
                             timeout=60, check=True)
        names = [n for n in out.stdout.decode().split("\0") if n]
    except (OSError, subprocess.CalledProcessError):
        names = [str(p.relative_to(REPO)) for p in REPO.rglob("*")
                 if p.is_file() and not SKIP_DIRS & set(p.relative_to(REPO).parts)]
    assert names, "found no files in the repository"
    return [REPO / n for n in names if Path(n).parts[0] not in SKIP_DIRS]


def outside_citations(paths: list[Path], root: Path = REPO) -> list[str]:
    """``path:line`` (relative to ``root``) of every line citing the directory outside."""
    hits = []
    for path in paths:
        try:
            text = path.read_text(encoding="utf-8")
        except (UnicodeDecodeError, FileNotFoundError):
            continue  # binary (a PNG) or deleted in the work tree
        for k, line in enumerate(text.splitlines(), 1):
            if OUTSIDE in line:
                hits.append(f"{path.relative_to(root)}:{k}: {line.strip()}")
    return hits


def test_no_tracked_file_outside_ci_cites_the_shared_directory():
    hits = outside_citations(tracked_files())
    assert not hits, "files point outside the repository:\n" + "\n".join(hits)


def test_no_tracked_file_names_a_source_file_the_repository_lacks():
    # The paper's errata and the house style are the developers' sources, not files of a clone:
    # the product cites docs/model.md and the paper's title instead.
    names = ("ERRATA" + ".md", "HOUSE_STYLE" + ".md", "ocilow_paper" + ".txt")
    here = Path(__file__).resolve()
    hits = [f"{p.relative_to(REPO)}:{k}" for p in tracked_files() if p.resolve() != here
            and p.suffix in {".py", ".md", ".yaml", ".txt", ".cfg", ".xml"}
            for k, line in enumerate(p.read_text(encoding="utf-8").splitlines(), 1)
            if any(n in line for n in names)]
    assert not hits, "files cite source files that a clone does not have:\n" + "\n".join(hits)


def test_the_check_finds_a_citation_when_there_is_one(tmp_path):
    # The scan itself must be able to fail: a file with a citation is reported by line.
    bad = tmp_path / "note.md"
    bad.write_text("fine\nsee " + OUTSIDE + "/ERRATA.md\n")
    (tmp_path / "image.png").write_bytes(b"\x89PNG\r\n\x1a\n\xff\xfe")
    hits = outside_citations([bad, tmp_path / "image.png"], root=tmp_path)
    assert hits == ["note.md:2: see " + OUTSIDE + "/ERRATA.md"]


LINK = re.compile(r"\]\(([^)#\s]+)(?:#[^)]*)?\)")


def markdown_files() -> list[Path]:
    return [REPO / "README.md", *sorted((REPO / "docs").glob("*.md"))]


@pytest.mark.parametrize("doc", markdown_files(), ids=lambda p: p.name)
def test_every_relative_link_of_the_docs_reaches_a_repository_file(doc):
    missing = []
    for target in LINK.findall(doc.read_text(encoding="utf-8")):
        if re.match(r"^[a-z]+:", target):  # https:, mailto:
            continue
        resolved = (doc.parent / target).resolve()
        if not resolved.exists() or REPO.resolve() not in (resolved, *resolved.parents):
            missing.append(target)
    assert not missing, f"{doc.name} links to files that are not in the repository: {missing}"
