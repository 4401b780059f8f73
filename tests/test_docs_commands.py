"""Every command README.md and docs/ mark as tested runs as printed.

A fenced block whose info string is ``sh test`` (GitHub shows it as ``sh``) is run, line by
line, by bash in the repository, with ``RUNS`` a fresh folder shared by the blocks of one page
(in their order on the page, so a page can build on its earlier blocks). Words after ``test``
of the form ``NAME=value`` are put in the environment: make takes them as the defaults of its
``?=`` variables, so ``sh test N=300`` runs the printed ``make triaxial P=800`` on a small scene
while the page shows the command a user types. A line fails the page when it exits non-zero
(a pipeline when any of its commands does: ``pipefail``); a block marked ``sh test fails`` must
exit non-zero (a documented refusal), and not as a broken command does (no such make target, no
such command, a Python traceback): a typo in a refusal is no refusal. A tested block indented
under a list item runs as one at the margin.

Blocks marked only ``sh`` are shown, not run (long campaigns, clusters, machines).
"""
import os
import re
import subprocess

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
#: a tested block, at the margin or indented under a list item (closed at its own indent)
FENCE = re.compile(r"^([ \t]*)```sh test([^\n]*)\n(.*?)^\1```", re.M | re.S)
#: what a broken command exits with or prints: a documented refusal must not look like it
BROKEN_STATUSES = (126, 127)
BROKEN_OUTPUT = ("No rule to make target", "command not found", "Traceback (most recent call last)")
#: the pages whose tested blocks run here
PAGES = ["README.md"] + sorted(os.path.join("docs", f) for f in os.listdir(os.path.join(ROOT, "docs"))
                               if f.endswith(".md"))


def blocks(text):
    """``[(env, expect_failure, [command, ...])]`` of a page's tested blocks, in order."""
    out = []
    for m in FENCE.finditer(text):
        indent, words = m.group(1), m.group(2).split()
        env = dict(w.split("=", 1) for w in words if "=" in w)
        cmds, cont = [], ""
        for line in m.group(3).splitlines():
            line = line[len(indent):] if line.startswith(indent) else line
            line = cont + (line.lstrip() if cont else line)
            if line.endswith("\\"):
                cont = line[:-1].rstrip() + " "
                continue
            cont = ""
            code = line.split(" #")[0].strip() if not line.lstrip().startswith("#") else ""
            if code:
                cmds.append(code)
        out.append((env, "fails" in words, cmds))
    return out


def run_page(text, runs, timeout=900):
    """Run a page's tested blocks; ``[failure message]`` (empty: every command behaved)."""
    bad = []
    for env, fails, cmds in blocks(text):
        for cmd in cmds:
            e = {**os.environ, "RUNS": str(runs), **env}
            r = subprocess.run(["bash", "-o", "pipefail", "-c", cmd], cwd=ROOT, env=e, capture_output=True, text=True,
                               timeout=timeout)
            out = r.stdout + r.stderr
            broken = r.returncode in BROKEN_STATUSES or any(b in out for b in BROKEN_OUTPUT)
            if (r.returncode != 0) != fails or (fails and broken):
                tail = out.strip().splitlines()[-5:]
                why = (" (a refusal was expected" + (", not a broken command)" if r.returncode else ")")) if fails else ""
                bad.append(f"`{cmd}` ({' '.join(f'{k}={v}' for k, v in env.items())}) exited {r.returncode}"
                           f"{why}: " + " | ".join(tail))
    return bad


def page_failures(page, runs):
    """The failures of the tested blocks of the markdown file ``page`` (:func:`run_page`)."""
    with open(page) as fh:
        return run_page(fh.read(), runs)


def test_blocks_are_read_as_printed():
    text = "x\n```sh test N=300\nmake a P=1   # comment\nmake b \\\n  C=2\n```\n```sh\nmake long\n```\n" \
           "```sh test fails\nmake bad\n```\n"
    assert blocks(text) == [({"N": "300"}, False, ["make a P=1", "make b C=2"]), ({}, True, ["make bad"])]
    listed = "1. first\n\n   ```sh test\n   make a \\\n     B=1\n   ```\n"
    assert blocks(listed) == [({}, False, ["make a B=1"])]


PLANTED = """# A page

1. Build it:

   ```sh
   make long-campaign         # shown, not run
   ```

2. Then:

   ```sh test
   make --no-print-directory -n help >/dev/null
   {broken}
   ```
"""


@pytest.mark.parametrize("broken", ["make no-such-target", "make no-such-target 2>&1 | tail -3",
                                    "no-such-command --help"])
def test_a_planted_broken_command_is_reported(tmp_path, broken):
    """A broken command in a page, in a list item, alone or piped into tail (which exits 0): the page
    fails, naming the command. Piped, and in a list item, it passed unseen."""
    page = tmp_path / "planted.md"
    page.write_text(PLANTED.format(broken=broken))
    bad = page_failures(str(page), tmp_path / "runs")
    assert len(bad) == 1 and f"`{broken}`" in bad[0], bad
    page.write_text(PLANTED.format(broken="true"))
    assert page_failures(str(page), tmp_path / "runs") == []


def test_a_refusal_that_succeeds_or_is_broken_is_reported(tmp_path):
    """A block marked ``fails`` must be refused: one that succeeds is reported, and so is one that
    fails only because it is broken (a misspelt target also exits 2)."""
    page = tmp_path / "refusal.md"
    for cmd, ok in (("make --no-print-directory check-params P=-1", True),
                    ("make --no-print-directory check-params P=800", False),      # not refused
                    ("make --no-print-directory chek-params P=-1", False),        # the typo exits 2 too
                    ("chek-params P=-1", False)):                                 # no such command: 127
        page.write_text(f"# Refusals\n\n```sh test fails\n{cmd}\n```\n")
        bad = page_failures(str(page), tmp_path / "runs")
        assert (bad == []) is ok, (cmd, bad)
        if not ok:
            assert f"`{cmd}`" in bad[0] and "a refusal was expected" in bad[0], bad


def test_a_broken_example_fails_the_page(tmp_path):
    good = "```sh test\ntrue\nmake -n --no-print-directory help >/dev/null\n```\n"
    assert run_page(good, tmp_path) == []
    broken = good + "```sh test\nmake no-such-target\n```\n"
    bad = run_page(broken, tmp_path)
    assert len(bad) == 1 and "`make no-such-target`" in bad[0] and "exited 2" in bad[0]
    refusal = "```sh test fails\nmake check-params P=-1\n```\n"
    assert run_page(refusal, tmp_path) == []
    assert run_page(refusal.replace("P=-1", "P=800"), tmp_path) != []


@pytest.mark.yade
@pytest.mark.slow
@pytest.mark.parametrize("page", PAGES)
def test_documented_commands_run_as_printed(page, tmp_path):
    path = os.path.join(ROOT, page)
    if not blocks(open(path).read()):
        pytest.skip(f"{page} marks no command as tested")
    assert page_failures(path, tmp_path) == []
