"""Every code block of README.md and docs/*.md runs as written and prints what it shows.

Python. Every fenced ``python`` block runs, with the repository root as the working
directory and ``__name__ == "__main__"`` (as in a script). The blocks of one page share
one namespace and run in page order, so a page reads as one script (a later block may
use the ``mdp`` of an earlier one); running one block alone first runs the page's blocks
before it. Each page gets a fresh directory for the ``/tmp/...`` paths its blocks name
(rewritten in the code, and back in what it prints), so a page that writes
``/tmp/api-rs6`` finds it empty on every test run. A block whose next fenced block is a
``text`` block, with at most one paragraph between them that starts with "Output", is an
*example with output*: what it prints to stdout is compared with the ``text`` block,
exactly up to trailing whitespace, where ``...`` matches any text (doctest's ELLIPSIS),
for the parts that cannot repeat, such as timings.

Shell. Every ``actorrl`` command in a ``bash``/``console``/``shell`` block, and every
inline code span of the prose that starts with ``actorrl`` (or ``.venv/bin/actorrl``),
names a subcommand and options that exist: the options are those ``actorrl SUB --help``
lists, read from the click command that renders that help. Repository paths in those
blocks (``scenarios/...``, ``tests/...``, ...) must exist. A shell block preceded by
``<!-- docs-test: run -->`` is cheap enough to run: each of its ``actorrl`` commands
runs through typer's CliRunner, its ``/tmp/...`` paths moved into a fresh directory, and
must exit with status 0 and print the lines of the page's next ``text`` block (progress
bars aside). Such a block also runs, in the page's directory and order, before the Python
blocks below it, which may read what it wrote.

A Python block that needs a running server, another process or minutes of work is
skipped with its reason, written in the page right before it as
``<!-- docs-test: skip: REASON -->``.
"""

from __future__ import annotations

import contextlib
import doctest
import io
import re
import shlex
import tomllib
from dataclasses import dataclass
from pathlib import Path

import pytest
import typer
from typer.testing import CliRunner

from actorrl.cli import app

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
FENCE = re.compile(r"^```(\w*)\s*$")
SKIP = re.compile(r"<!--\s*docs-test:\s*skip:\s*(.+?)\s*-->")
RUN = re.compile(r"<!--\s*docs-test:\s*run\s*-->")
SHELLS = {"bash", "console", "shell", "sh"}
INLINE = re.compile(r"`((?:\.venv/bin/)?actorrl [^`]+)`")
REPO_DIRS = ("actorrl/", "scenarios/", "tests/", "benchmarks/", "docs/")
GROUP = typer.main.get_command(app)
COMMANDS = GROUP.commands
"""The ``actorrl`` subcommands by name (click commands: what ``--help`` prints)."""


@dataclass(frozen=True)
class Block:
    """One fenced block: ``line`` is its opening fence's line number (1-based)."""

    line: int
    end: int
    lang: str
    text: str
    before: str
    """The text between the previous block (or the page's start) and this one."""


@dataclass(frozen=True)
class Example:
    """A Python block, with the output the page shows (if any) and its skip reason."""

    line: int
    code: str
    expected: str | None
    skip: str | None


def blocks(page: Path) -> list[Block]:
    """The fenced blocks of a Markdown page, in order."""
    lines = page.read_text().split("\n")
    found: list[Block] = []
    previous_end, i = 0, 0
    while i < len(lines):
        match = FENCE.match(lines[i])
        if not match:
            i += 1
            continue
        j = i + 1
        while not lines[j].startswith("```"):
            j += 1
        found.append(Block(i + 1, j + 1, match.group(1), "\n".join(lines[i + 1: j]),
                           "\n".join(lines[previous_end:i])))
        previous_end, i = j + 1, j + 1
    return found


def marker(before: str, pattern: re.Pattern) -> re.Match | None:
    """``pattern`` in the last three lines before a block."""
    return pattern.search("\n".join(before.rstrip("\n").split("\n")[-3:]))


def examples(page: Path) -> list[Example]:
    """Every Python block of a page, in page order."""
    found = []
    page_blocks = blocks(page)
    for k, block in enumerate(page_blocks):
        if block.lang != "python":
            continue
        expected = None
        if k + 1 < len(page_blocks) and page_blocks[k + 1].lang == "text":
            between = page_blocks[k + 1].before.strip()
            if not between or ("\n\n" not in between and between.startswith("Output")):
                expected = page_blocks[k + 1].text
        skip = marker(block.before, SKIP)
        found.append(Example(block.line, block.text, expected, skip.group(1) if skip else None))
    return found


def command_lines(text: str) -> list[str]:
    """The shell lines of a block, continuations joined and comments dropped."""
    joined = text.replace("\\\n", " ")
    lines = []
    for line in joined.split("\n"):
        line = re.sub(r"(^|\s)#.*$", "", line).strip()
        if line:
            lines.append(line)
    return lines


def actorrl_command(line: str) -> list[str] | None:
    """``["actorrl", SUB, ...]`` from a shell line that runs ``actorrl``, else None."""
    words = shlex.split(line)
    while words and re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*=\S*", words[0]):
        words = words[1:]  # VAR=value prefixes
    if not words or not (words[0] == "actorrl" or words[0].endswith("/actorrl")):
        return None
    return ["actorrl", *words[1:]]


def shell_commands(page: Path) -> list[tuple[int, list[str]]]:
    """``(line, argv)`` of every ``actorrl`` command in a page's shell blocks and prose."""
    found = []
    for block in blocks(page):
        if block.lang in SHELLS:
            for line in command_lines(block.text):
                argv = actorrl_command(line)
                if argv is not None:
                    found.append((block.line, argv))
    for number, line in enumerate(page.read_text().split("\n"), start=1):
        if line.startswith("```"):
            continue
        for span in INLINE.findall(line):
            found.append((number, ["actorrl", *shlex.split(span)[1:]]))
    return found


def options_of(argv: list[str]) -> list[str]:
    """The option names an ``actorrl`` command line uses (``[--out DIR]`` included)."""
    names = []
    for word in argv[2:]:
        word = word.strip("[]")
        if word.startswith("-") and word != "-" and not re.fullmatch(r"-\d.*", word):
            names.append(word.split("=", 1)[0])
    return names


def repository_paths(text: str) -> list[str]:
    """Words of a shell block that name a path inside the repository."""
    words = re.findall(r"[\w./-]+", text)
    return [w.rstrip(".,") for w in words if w.startswith(REPO_DIRS)]


PYTHON_CASES = [
    pytest.param(page, n, example, id=f"{page.name}:{example.line}")
    for page in PAGES
    for n, example in enumerate(examples(page))
]
SHELL_CASES = [
    pytest.param(page, line, argv, id=f"{page.name}:{line}:{' '.join(argv[:2])}")
    for page in PAGES
    for line, argv in shell_commands(page)
]
RUN_CASES = [
    pytest.param(page, block, following, id=f"{page.name}:{block.line}")
    for page in PAGES
    for block, following in zip(blocks(page), [*blocks(page)[1:], None], strict=True)
    if block.lang in SHELLS and marker(block.before, RUN)
]
NAMESPACES: dict[Path, tuple[dict, int, Path]] = {}
"""Each page's namespace, the line of the last block run in it so far and its ``/tmp``."""


def page_steps(page: Path) -> list[tuple[int, Example | Block]]:
    """A page's Python examples and cheap (``run``) shell blocks, in page order: what a
    reader runs, so a Python block may read what a shell block above it wrote."""
    steps: list[tuple[int, Example | Block]] = [(e.line, e) for e in examples(page)]
    steps += [(b.line, b) for b in blocks(page) if b.lang in SHELLS and marker(b.before, RUN)]
    return sorted(steps, key=lambda step: step[0])


def run_shell(page: Path, block: Block, tmp: Path) -> str:
    """Run a shell block's ``actorrl`` commands through typer's CliRunner from the
    repository root, their ``/tmp/`` paths in ``tmp``; what they printed, ``tmp`` shown
    as ``/tmp`` again."""
    runner = CliRunner(env={"COLUMNS": "200"})
    output = []
    with contextlib.chdir(ROOT):
        for line in command_lines(block.text):
            argv = actorrl_command(line)
            assert argv is not None, f"{page.name}:{block.line}: only actorrl commands run: {line}"
            args = [re.sub(r"^/tmp/", f"{tmp}/", word) for word in argv[1:]]
            result = runner.invoke(app, args)
            assert result.exit_code == 0, (line, result.output, result.exception)
            output.append(result.output.replace(f"{tmp}/", "/tmp/"))
    return "".join(output)


def run_python(page: Path, code: str, line: int, namespace: dict, tmp: Path) -> str:
    """Run a block in ``namespace`` from the repository root, its ``/tmp/`` paths in
    ``tmp``; what it printed, with ``tmp`` shown as ``/tmp`` again."""
    code = re.sub(r"(?<![\w.])/tmp/", f"{tmp}/", code)
    out = io.StringIO()
    with contextlib.chdir(ROOT), contextlib.redirect_stdout(out):
        exec(compile(code, f"{page.name}:{line}", "exec"), namespace)
    return out.getvalue().replace(f"{tmp}/", "/tmp/")


def matches(expected: str, got: str) -> bool:
    """``got`` is ``expected`` up to trailing whitespace, ``...`` matching anything."""
    def normal(text: str) -> str:
        return "\n".join(line.rstrip() for line in text.rstrip().split("\n")) + "\n"
    return doctest.OutputChecker().check_output(normal(expected), normal(got),
                                                doctest.ELLIPSIS)


def test_the_rules_find_the_blocks():
    pages = {case.values[0].name for case in PYTHON_CASES}
    assert {"README.md", "index.md", "runtime.md", "gossip.md", "api.md"} <= pages
    assert len(PYTHON_CASES) >= 30
    assert sum(case.values[2].expected is not None for case in PYTHON_CASES) >= 20
    assert {argv[1] for *_, argv in (case.values for case in SHELL_CASES)} >= {
        "run", "plot", "report", "serve", "agent", "peer"}
    assert RUN_CASES


def test_the_parsers_read_what_they_should(tmp_path):
    page = tmp_path / "page.md"
    page.write_text(
        "Intro `actorrl run X.toml --jobs 2`.\n\n"
        "<!-- docs-test: skip: needs a server -->\n"
        "```python\nprint(1)\n```\n\nOutput:\n\n```text\n1\n```\n\n"
        "```python\nx = 2\n```\n\nA paragraph.\n\nAnother.\n\n```text\nnot output\n```\n\n"
        "```bash\nexport T=1\nACTORRL_TOKEN=t .venv/bin/actorrl agent --url U \\\n"
        "  --retries 3   # comment --no-such\nactorrl run scenarios/none.toml [--out DIR]\n```\n")
    assert examples(page) == [Example(4, "print(1)", "1", "needs a server"),
                              Example(14, "x = 2", None, None)]
    assert shell_commands(page) == [
        (26, ["actorrl", "agent", "--url", "U", "--retries", "3"]),
        (26, ["actorrl", "run", "scenarios/none.toml", "[--out", "DIR]"]),
        (1, ["actorrl", "run", "X.toml", "--jobs", "2"]),
    ]
    assert options_of(["actorrl", "run", "s.toml", "[--out", "DIR]", "--seeds=3", "-j"]) == [
        "--out", "--seeds", "-j"]
    assert repository_paths(blocks(page)[-1].text) == ["scenarios/none.toml"]
    assert matches("a ... c\nd", "a b c  \nd\n") and not matches("a\nb", "a\nc")


@pytest.mark.parametrize(("page", "n", "example"), PYTHON_CASES)
def test_a_python_block_runs_and_prints_what_the_page_shows(page, n, example,
                                                            tmp_path_factory):
    if example.skip:
        pytest.skip(example.skip)
    if page not in NAMESPACES:
        NAMESPACES[page] = ({"__name__": "__main__"}, 0, tmp_path_factory.mktemp(page.stem))
    namespace, done, tmp = NAMESPACES[page]
    for line, earlier in page_steps(page):  # the page's blocks before this one, in order
        if done < line < example.line:
            if isinstance(earlier, Block):
                run_shell(page, earlier, tmp)
            elif not earlier.skip:
                run_python(page, earlier.code, earlier.line, namespace, tmp)
    NAMESPACES[page] = (namespace, example.line, tmp)
    got = run_python(page, example.code, example.line, namespace, tmp)
    if example.expected is not None:
        assert matches(example.expected, got), (
            f"{page.name}:{example.line} prints\n{got}\nbut the page shows\n{example.expected}"
        )


@pytest.mark.parametrize(("page", "line", "argv"), SHELL_CASES)
def test_a_shell_command_names_existing_options(page, line, argv):
    if len(argv) > 1 and argv[1].startswith("-"):  # actorrl --help
        known = {opt for param in GROUP.params for opt in param.opts} | {"--help"}
        assert argv[1] in known, f"{page.name}:{line}: actorrl has no option {argv[1]}"
        return
    assert len(argv) > 1 and argv[1] in COMMANDS, (
        f"{page.name}:{line}: 'actorrl {argv[1] if len(argv) > 1 else ''}' is not a "
        f"subcommand; actorrl has {sorted(COMMANDS)}")
    command = COMMANDS[argv[1]]
    known = {opt for param in command.params for opt in (*param.opts, *param.secondary_opts)}
    known |= {"--help"}
    unknown = [name for name in options_of(argv) if name not in known]
    assert not unknown, (
        f"{page.name}:{line}: 'actorrl {argv[1]}' has no option {unknown}; "
        f"'actorrl {argv[1]} --help' lists {sorted(k for k in known if k.startswith('-'))}")


@pytest.mark.parametrize("page", PAGES, ids=lambda page: page.name)
def test_shell_blocks_name_paths_that_exist(page):
    missing = [(block.line, path) for block in blocks(page) if block.lang in SHELLS
               for path in repository_paths(block.text) if not (ROOT / path).exists()]
    assert not missing, f"{page.name}: shell blocks name missing paths {missing}"


def requirement_names(project: dict, requirements: list[str]) -> set[str]:
    """The distribution names of ``requirements``, the project's own extras expanded."""
    names: set[str] = set()
    for requirement in requirements:
        match = re.match(r"([A-Za-z0-9_.-]+)(?:\[([^\]]*)\])?", requirement)
        assert match, requirement
        name, extras = match.group(1).lower(), match.group(2)
        if name == project["name"].lower():
            for extra in (extras or "").split(","):
                optional = project["optional-dependencies"][extra.strip()]
                names |= requirement_names(project, optional)
        else:
            names.add(name)
    return names


def test_the_readme_names_what_the_quick_start_installs():
    """The README's paragraph on the first install names every package of the install and
    of the test extra, and no optional package that neither pulls in."""
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    installed = requirement_names(project, project["dependencies"]) | requirement_names(
        project, project["optional-dependencies"]["test"])
    optional = set().union(*(requirement_names(project, group) for group in
                             project["optional-dependencies"].values()))
    readme = (ROOT / "README.md").read_text()
    paragraph = readme[readme.index("The first call of a task creates"):].split("\n\n")[0]
    words = set(re.findall(r"[a-z0-9][a-z0-9_.-]*[a-z0-9]", paragraph.lower()))
    assert not installed - words, f"README.md does not name {sorted(installed - words)}"
    assert not (optional & words) - installed, (
        f"README.md names {sorted((optional & words) - installed)}, which the Quick start "
        "does not install")


@pytest.mark.parametrize("name", sorted(COMMANDS))
def test_every_subcommand_has_help(name):
    result = CliRunner().invoke(app, [name, "--help"])
    assert result.exit_code == 0 and "Usage" in result.output


@pytest.mark.parametrize(("page", "block", "following"), RUN_CASES)
def test_a_cheap_shell_block_runs_and_prints_what_the_page_shows(page, block, following,
                                                                 tmp_path):
    got_all = run_shell(page, block, tmp_path)
    if following is not None and following.lang == "text" and not following.before.strip():
        want = "\n".join(line for line in following.text.split("\n") if "━━" not in line)
        got = "\n".join(line for line in got_all.split("\n") if "━━" not in line)
        assert matches(want, got), f"{page.name}:{block.line} prints\n{got}\nnot\n{want}"
