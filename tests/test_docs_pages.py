"""The reference pages of docs/ stay reference pages.

* every ``docs/*.md`` (``docs/notes/`` aside: dated records) has at most 400 lines;
* none names a commit hash, a time of day or the history of a working session (those go to a
  dated note, ``docs/notes/<date>-<topic>.md``);
* every relative link of README.md and ``docs/*.md`` (``[text](page.md#anchor)``, images too)
  points to an existing file and, for a markdown page, to an existing heading anchor (GitHub's
  slug of the heading, or an explicit ``<a id="...">``).
"""
import os
import re
import unicodedata

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DOCS = os.path.join(ROOT, "docs")
#: the reference pages: docs/*.md, not docs/notes/
PAGES = sorted(os.path.join("docs", f) for f in os.listdir(DOCS) if f.endswith(".md"))
MAX_LINES = 400
#: pages being written on another branch: links to them are checked once they exist here
PENDING = {"docs/preparations.md"}

#: a word of 7–40 hex digits (lower case, as git prints them) with both a digit and a letter;
#: not part of a path or a name (a content hash in a folder name, ``…-cfb28951f2f1/``)
HEX_WORD = re.compile(r"(?<![\w./-])[0-9a-f]{7,40}(?![\w/-])")
TIME_OF_DAY = re.compile(r"\b\d{1,2}:\d{2}(?::\d{2})?\s*(?:UTC|GMT|CET|CEST|am|pm|AM|PM)\b"
                         r"|\bat \d{1,2}:\d{2}\b")
SESSION = re.compile(r"\btoday\b|\byesterday\b|\bthis session\b|\bearlier we\b|\bsession \d\b", re.I)
LINK = re.compile(r"!?\[(?:[^\]\[]|\[[^\]]*\])*\]\(([^)\s]+)(?:\s+\"[^\"]*\")?\)")
HEADING = re.compile(r"^(#{1,6})\s+(.*?)\s*#*\s*$")
HTML_ANCHOR = re.compile(r"<a\s+(?:id|name)=\"([^\"]+)\"")
FENCE = re.compile(r"^(```|~~~)")


def read(page):
    with open(os.path.join(ROOT, page), encoding="utf-8") as f:
        return f.read()


def prose(text):
    """The page's lines outside fenced code blocks, with inline code blanked: ``[(line number, text)]``."""
    out, fenced = [], False
    for i, line in enumerate(text.splitlines(), 1):
        if FENCE.match(line.lstrip()):
            fenced = not fenced
            continue
        if not fenced:
            out.append((i, re.sub(r"`[^`]*`", "``", line)))
    return out


def is_hash(word):
    return bool(re.search(r"[0-9]", word) and re.search(r"[a-f]", word))


def hashes(text):
    """``[(line, word)]``: the commit-hash-like words of a page (code blocks included)."""
    return [(i, m.group(0)) for i, line in enumerate(text.splitlines(), 1)
            for m in HEX_WORD.finditer(line) if is_hash(m.group(0))]


def slug(heading):
    """GitHub's anchor of a heading's text: links and inline markup reduced to their text,
    lower case, punctuation, symbols and other numbers (², ₁, ½) dropped (letters, digits,
    marks, ``_``, ``-`` kept), spaces → ``-``."""
    text = re.sub(r"!?\[([^\]]*)\]\([^)]*\)", r"\1", heading)
    text = re.sub(r"<[^>]+>", "", text).lower()
    kept = "".join(c for c in text if c in " -_" or unicodedata.category(c)[0] in "LM"
                   or unicodedata.category(c) in ("Nd", "Nl"))
    return kept.replace(" ", "-")


def anchors(text):
    """Every anchor a page defines: its headings' slugs (repeats numbered as GitHub does) and
    explicit ``<a id>`` / ``<a name>`` anchors."""
    seen, out = {}, set()
    fenced = False
    for line in text.splitlines():
        if FENCE.match(line.lstrip()):
            fenced = not fenced
            continue
        if fenced:
            continue
        out.update(HTML_ANCHOR.findall(line))
        m = HEADING.match(line)
        if m:
            s = slug(m.group(2))
            n = seen.get(s, 0)
            seen[s] = n + 1
            out.add(s if n == 0 else f"{s}-{n}")
    return out


def broken_links(page):
    """``[message]``: the relative links of ``page`` whose file or anchor does not exist."""
    bad = []
    for i, line in prose(read(page)):
        for m in LINK.finditer(line):
            target = m.group(1)
            if re.match(r"[a-z][a-z0-9+.-]*:", target):      # http:, https:, mailto:
                continue
            path, _, anchor = target.partition("#")
            dest = os.path.normpath(os.path.join(os.path.dirname(page), path)) if path else page
            if dest in PENDING and not os.path.exists(os.path.join(ROOT, dest)):
                continue
            if not os.path.exists(os.path.join(ROOT, dest)):
                bad.append(f"{page}:{i}: {target}: no file {dest}")
            elif anchor and dest.endswith(".md") and anchor not in anchors(read(dest)):
                bad.append(f"{page}:{i}: {target}: no heading #{anchor} in {dest}")
    return bad


def test_slug_is_githubs():
    assert slug("Bringing your own packing (`PREP=none`)") == "bringing-your-own-packing-prepnone"
    assert slug("10. Numerics, accuracy and cost") == "10-numerics-accuracy-and-cost"
    assert slug("Is ε_aniso ten times |ε_iso|?") == "is-ε_aniso-ten-times-ε_iso"
    assert slug("4. Consolidation at q = 0 (Eqs. 4–10) and the question of p₁") == \
        "4-consolidation-at-q--0-eqs-410-and-the-question-of-p"
    assert anchors("# A\n## A\n```\n# not a heading\n```\n<a id=\"x\"></a>\n") == {"a", "a-1", "x"}


def test_the_checks_find_what_they_look_for(tmp_path):
    assert hashes("at commit 9b2d43b, `a77b7cd^`\n") == [(1, "9b2d43b"), (1, "a77b7cd")]
    assert hashes("runs/user-crystal-fcc-c3-cfb28951f2f1/ 1234567 deadbeef 0.6153 2e+07\n") == []
    assert TIME_OF_DAY.search("took 1.06 ms at 09:29 UTC") and TIME_OF_DAY.search("and at 10:38, load")
    assert not TIME_OF_DAY.search("--time=00:58:00, a ratio 3:1")
    assert SESSION.search("Today's default") and not SESSION.search("the sessions of a campaign")


@pytest.mark.parametrize("page", PAGES)
def test_a_page_is_at_most_400_lines(page):
    n = len(read(page).splitlines())
    assert n <= MAX_LINES, f"{page} has {n} lines (at most {MAX_LINES}): split it by topic"


#: the README a newcomer reads in two minutes (emcee's, freud's and MDAnalysis's are 2-5 k)
README_MAX_CHARACTERS = 8000


def test_the_readme_is_at_most_8000_characters():
    """Counted as its UTF-8 bytes too, as a file listing shows it (σ, ε, → are two or three)."""
    text = read("README.md")
    n, b = len(text), len(text.encode("utf-8"))
    assert n <= README_MAX_CHARACTERS, f"README.md has {n} characters (at most {README_MAX_CHARACTERS})"
    assert b <= README_MAX_CHARACTERS, f"README.md is {b} bytes in UTF-8 (at most {README_MAX_CHARACTERS})"


@pytest.mark.parametrize("page", PAGES)
def test_a_page_names_no_commit_time_or_session(page):
    text = read(page)
    found = [f"{page}:{i}: commit-like {w}" for i, w in hashes(text)]
    found += [f"{page}:{i}: time of day {m.group(0)!r}" for i, line in enumerate(text.splitlines(), 1)
              for m in TIME_OF_DAY.finditer(line)]
    found += [f"{page}:{i}: session history {m.group(0)!r}" for i, line in enumerate(text.splitlines(), 1)
              for m in SESSION.finditer(line)]
    assert not found, "a reference page says what is true now; put these in a dated docs/notes/ page:\n" + \
        "\n".join(found)


@pytest.mark.parametrize("page", ["README.md"] + PAGES)
def test_relative_links_lead_to_a_file_and_a_heading(page):
    bad = broken_links(page)
    assert not bad, "\n".join(bad)
