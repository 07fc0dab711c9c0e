"""The docs site: its reference pages are current, every code block on a page is a file the tests run (included
with pymdownx.snippets, never copied), and every command in the shell snippets parses."""

import re
import shlex
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
DOCS = ROOT / "docs"
SNIPPET = re.compile(r'^--8<-- "(?P<path>[^"]+)"$')


def fenced_blocks(text: str) -> list[str]:
    return re.findall(r"^```[^\n]*\n(.*?)^```", text, flags=re.S | re.M)


def test_the_reference_pages_are_generated_and_current():
    from mpic.docs import main

    assert main(["--check", str(DOCS / "reference")]) == 0, "run: python -m mpic.docs --write docs/reference"


def test_the_readme_links_into_the_docs_and_has_two_setup_commands():
    text = (ROOT / "README.md").read_text()
    assert len(text.splitlines()) <= 150
    for page in re.findall(r"\]\((docs/[^)#]+)", text):
        assert (ROOT / page).is_file(), page
    setup = text.split("## Set up", 1)[1].split("##", 1)[0]
    assert re.findall(r"^make \w+", fenced_blocks(setup)[0], flags=re.M) == ["make demo", "make test"]


def files_the_tests_run() -> set[Path]:
    """The files a test runs: the Python examples (test_python_example_runs), the C++ examples (built and run by
    ctest), the shell snippets (test_the_documented_commands_parse), the campaign spec snippet (test_campaign)."""
    cpp_built = set(re.findall(r"\b(\d\d_\w+\.cpp)\b", (ROOT / "examples" / "CMakeLists.txt").read_text()))
    files = set((ROOT / "examples").glob("[0-9][0-9]_*.py"))
    files |= {ROOT / "examples" / name for name in cpp_built}
    files |= set((DOCS / "snippets").glob("*.sh")) | {DOCS / "snippets" / "campaign_spec.yaml"}
    return files


def test_every_code_block_on_a_page_is_included_from_a_file_a_test_runs():
    pages = sorted(DOCS.rglob("*.md"))
    assert len(pages) >= 15
    allowed, included = files_the_tests_run(), 0
    for page in pages:
        for block in fenced_blocks(page.read_text()):
            lines = block.strip().splitlines()
            m = SNIPPET.match(lines[0]) if len(lines) == 1 else None
            assert m, f"{page.relative_to(ROOT)}: a code block that is not one snippet include:\n{block}"
            assert ROOT / m["path"] in allowed, f"{page.relative_to(ROOT)}: {m['path']} is not a file a test runs"
            included += 1
    assert included >= 10


def documented_commands() -> list[list[str]]:
    """Each command line of the shell snippets (continuations joined, comments dropped), split as a shell would."""
    out = []
    for f in sorted((DOCS / "snippets").glob("*.sh")):
        text = f.read_text().replace("\\\n", " ")
        for line in text.splitlines():
            words = shlex.split(line, comments=True)
            if words:
                out.append(words)
    return out


def test_the_documented_commands_parse():
    import click
    import typer
    from mpic.cli import app

    cli = typer.main.get_command(app)
    targets = set(re.findall(r"^([\w-]+):", (ROOT / "Makefile").read_text(), flags=re.M))
    checked = 0
    for words in documented_commands():
        if words[:2] == ["xvfb-run", "-a"]:
            words = words[2:]
        if words[0] == "make":
            assert words[1] in targets, words
        elif words[0] == "mpic":
            sub = cli.get_command(click.Context(cli), words[1])
            assert sub is not None, words
            try:
                sub.make_context(words[1], words[2:])
            except click.exceptions.UsageError as e:
                pytest.fail(f"{' '.join(words)}: {e}")
        elif words[0] != "cmake":  # the C++ package's commands: the same steps as ctest installed_package
            pytest.fail(f"a documented command no test checks: {' '.join(words)}")
        checked += 1
    assert checked >= 20
