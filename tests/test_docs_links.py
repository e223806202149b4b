"""Every document the repository points to is in the repository.

A user of the package has the repository only: no file may cite the team's internal documents,
every relative Markdown link must resolve (file and, for a Markdown target, the #anchor), and every
"file.md §N.M" reference must name a file that has a heading numbered N.M.
"""
import os
import re
import subprocess

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
TEXT = (".md", ".py", ".yaml", ".yml", ".smk", ".rst", ".txt", ".csv", ".toml", ".cfg", "")
# the internal documents (names assembled so that this file does not match itself)
INTERNAL = ["MODEL" + ".md", "DESIGN" + ".md", "NOTES" + ".md", "STYLE" + ".md", "../" + "shared"]


def _tracked():
    out = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True)
    if out.returncode != 0:
        pytest.skip("not a git checkout")
    files = []
    for f in out.stdout.splitlines():
        if os.path.splitext(f)[1] in TEXT and os.path.isfile(os.path.join(ROOT, f)):
            files.append(f)
    return files


def _read(f):
    try:
        with open(os.path.join(ROOT, f), encoding="utf-8") as fh:
            return fh.read()
    except UnicodeDecodeError:
        return ""


def _headings(path):
    with open(path, encoding="utf-8") as fh:
        text = fh.read()
    text = re.sub(r"```.*?```", "", text, flags=re.S)
    return [m.group(1).strip() for m in re.finditer(r"^#{1,6}\s+(.+)$", text, flags=re.M)]


def _slug(heading):
    """GitHub's anchor of a heading: lower case, punctuation dropped, spaces to hyphens."""
    h = re.sub(r"[^\w\- ]", "", heading.lower().replace("`", ""))
    return h.replace(" ", "-")


def test_no_file_cites_an_internal_document():
    bad = []
    for f in _tracked():
        text = _read(f)
        for name in INTERNAL:
            for m in re.finditer(re.escape(name), text):
                line = text.count("\n", 0, m.start()) + 1
                bad.append(f"{f}:{line}: {name}")
    assert not bad, "references to documents outside the repository:\n" + "\n".join(bad)


LINK = re.compile(r"(?<!!)\[[^\]]*\]\(([^)\s]+)(?:\s+\"[^\"]*\")?\)|!\[[^\]]*\]\(([^)\s]+)\)")


def test_markdown_links_resolve():
    bad = []
    for f in _tracked():
        if not f.endswith(".md"):
            continue
        text = re.sub(r"```.*?```", "", _read(f), flags=re.S)
        for m in LINK.finditer(text):
            target = m.group(1) or m.group(2)
            if re.match(r"^[a-z]+:", target):  # http:, https:, mailto:
                continue
            path, _, anchor = target.partition("#")
            full = os.path.normpath(os.path.join(ROOT, os.path.dirname(f), path)) if path else \
                os.path.join(ROOT, f)
            if not os.path.exists(full):
                bad.append(f"{f}: link to missing {target}")
                continue
            if anchor and full.endswith(".md"):
                slugs = {_slug(h) for h in _headings(full)}
                if anchor.lower() not in slugs:
                    bad.append(f"{f}: link to {target}: no heading with that anchor")
    assert not bad, "\n".join(bad)


SECTION = re.compile(r"((?:[\w\-]+/)*[\w\-]+\.md)(?:\]\([^)]*\))?\s*§\s*(\d+(?:\.\d+)*)")


def test_section_references_name_existing_sections():
    bad, seen = [], 0
    for f in _tracked():
        text = _read(f)
        for m in SECTION.finditer(text):
            doc, number = m.group(1), m.group(2)
            cands = [os.path.join(ROOT, doc), os.path.join(ROOT, os.path.dirname(f), doc),
                     os.path.join(ROOT, "docs", os.path.basename(doc))]
            path = next((c for c in cands if os.path.isfile(c)), None)
            if path is None:
                bad.append(f"{f}: {doc} §{number}: no such file")
                continue
            seen += 1
            if not any(re.match(rf"{re.escape(number)}(\.|\s)", h) for h in _headings(path)):
                bad.append(f"{f}: {doc} §{number}: no heading numbered {number}")
    assert seen > 20  # the code cites the model document throughout
    assert not bad, "\n".join(bad)
