"""Every printed output in docs/*.md is what its code prints now.

The rule: a fenced ``python`` block whose next fenced block is a ``text`` block, with at
most one paragraph between them that starts with "Output", is an *example with output*.
The test runs the Python block (the repository root as the working directory, stdout
captured) and compares what it printed with the ``text`` block, exactly up to trailing
whitespace; ``...`` in the page matches any text (doctest's ELLIPSIS), for the parts
that cannot repeat, such as timings. The examples of one page share one namespace and
run in page order, so a page reads as one script (a later example may use the ``mdp``
of an earlier one).

An example that needs a running server, another process or minutes of work is skipped
with its reason, written in the page right before the Python block as
``<!-- docs-test: skip: REASON -->``, or listed in ``SKIPPED`` below for pages this
test's authors do not edit.
"""

from __future__ import annotations

import contextlib
import doctest
import io
import itertools
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
FENCE = re.compile(r"^```(\w*)\s*$")
SKIP = re.compile(r"<!--\s*docs-test:\s*skip:\s*(.+?)\s*-->")
SKIPPED: dict[tuple[str, int], str] = {
    ("experiments.md", 1): "spawns worker processes and writes /tmp/api-rs6; its counts "
                           "assume a fresh directory",
}
"""``(page, n)`` → reason: the n-th example of a page (1-based), skipped."""
NAMESPACES: dict[str, dict] = {}
"""Each page's namespace, shared by its examples."""


def examples(page: Path) -> list[tuple[int, str, str, str | None]]:
    """``(line, code, expected output, skip reason)`` of every example with output."""
    lines = page.read_text().split("\n")
    blocks: list[tuple[int, int, str]] = []  # (first line, closing line, language)
    i = 0
    while i < len(lines):
        match = FENCE.match(lines[i])
        if match:
            j = i + 1
            while not lines[j].startswith("```"):
                j += 1
            blocks.append((i, j, match.group(1)))
            i = j + 1
        else:
            i += 1
    found = []
    for (start, end, lang), following in itertools.pairwise(blocks):
        if lang != "python" or following[2] != "text":
            continue
        between = "\n".join(lines[end + 1: following[0]]).strip()
        if between and ("\n\n" in between or not between.startswith("Output")):
            continue
        before = "\n".join(lines[max(0, start - 3): start])
        skip = SKIP.search(before)
        found.append((start + 1, "\n".join(lines[start + 1: end]),
                      "\n".join(lines[following[0] + 1: following[1]]),
                      skip.group(1) if skip else None))
    return found


CASES = [
    pytest.param(page, n, *example, id=f"{page.name}:{example[0]}")
    for page in sorted(DOCS.glob("*.md"))
    for n, example in enumerate(examples(page), start=1)
]


def test_the_rule_finds_the_examples():
    assert len(CASES) >= 10
    assert any(page.name == "runtime.md" for page, *_ in (c.values for c in CASES))


@pytest.mark.parametrize(("page", "n", "line", "code", "expected", "skip"), CASES)
def test_a_page_prints_what_its_code_prints(page, n, line, code, expected, skip,
                                            monkeypatch):
    reason = skip or SKIPPED.get((page.name, n))
    if reason:
        pytest.skip(reason)
    monkeypatch.chdir(ROOT)
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        namespace = NAMESPACES.setdefault(page.name, {"__name__": "__docs__"})
        exec(compile(code, f"{page.name}:{line}", "exec"), namespace)
    got = "\n".join(line.rstrip() for line in out.getvalue().rstrip().split("\n"))
    want = "\n".join(line.rstrip() for line in expected.rstrip().split("\n"))
    checker = doctest.OutputChecker()
    assert checker.check_output(want + "\n", got + "\n", doctest.ELLIPSIS), (
        f"{page.name}:{line} prints\n{got}\n\nbut the page shows\n{want}"
    )

