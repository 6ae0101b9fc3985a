"""The documentation runs: the README's set-up commands are the ones CI runs, every Python
example of README.md and docs/*.md runs as written, every relative link points at a file."""

from __future__ import annotations

import re
import shlex
from pathlib import Path

import pytest
from cli_runs import Run, run_code

ROOT = Path(__file__).parent.parent
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]


def _readme_commands() -> list[str]:
    text = (ROOT / "README.md").read_text()
    setup = text.split("## Set up", 1)[1].split("\n## ", 1)[0]
    return re.findall(r"```bash\n(.+?)\n```", setup)


def test_readme_has_two_setup_commands():
    cmds = _readme_commands()
    assert len(cmds) == 2, cmds
    assert cmds[0].startswith("pip install . && kr16kin ")
    assert "pytest" in cmds[1]


def test_ci_runs_the_readme_test_command_verbatim():
    ci = (ROOT / ".ci" / "run").read_text().splitlines()
    assert _readme_commands()[1] in ci


def _python_blocks() -> list[tuple[str, str]]:
    """``(page:k, code)`` for every fenced Python block of the README and of docs/*.md."""
    out = []
    for page in PAGES:
        for k, code in enumerate(re.findall(r"```python\n(.*?)```", page.read_text(), re.S)):
            out.append((f"{page.relative_to(ROOT)}:{k}", code))
    return out


@pytest.fixture(scope="module")
def example_runs(tmp_path_factory) -> dict[str, Run]:
    """Every Python example run once, each in a process of its own forked from one that imported kr16kin
    and loaded its kernels (tests/cli_runs.py: one interpreter start-up for all of them), each in an
    empty scratch directory, as ``python -c`` would run it."""
    return run_code({**dict(_python_blocks()), **_RUNNER_CHECKS}, tmp_path_factory.mktemp("examples"))


#: Sources run beside the examples (same driver) to show that a broken example fails and that one
#: example's state does not reach the next: the first sets a module attribute, an environment variable
#: and a file in its folder, the second must see none of them.
_RUNNER_CHECKS = {
    "runner:raises": "import kr16kin\nraise RuntimeError('broken example')\n",
    "runner:exits": "import sys\nsys.exit(3)\n",
    "runner:writes": ("import os, json, kr16kin\nkr16kin.leaked = 1\nos.environ['KR16KIN_LEAK'] = '1'\n"
                      "open('leak.txt', 'w').write('x')\n"),
    "runner:reads": ("import os, sys, kr16kin\nassert __name__ == '__main__' and sys.argv == ['-c']\n"
                     "assert not hasattr(kr16kin, 'leaked') and 'KR16KIN_LEAK' not in os.environ\n"
                     "assert os.listdir('.') == [] and 'json' not in dir()\n"),
}


def test_example_runner_fails_broken_examples_and_isolates_them(example_runs):
    """The runner behind test_python_examples_run: an uncaught exception is exit 1 with its traceback,
    ``sys.exit(3)`` is 3, and an example after another sees neither its module state, its environment
    nor its files."""
    raises = example_runs["runner:raises"]
    assert raises.code == 1 and "RuntimeError: broken example" in raises.stderr
    assert example_runs["runner:exits"].code == 3
    assert example_runs["runner:writes"].code == 0, example_runs["runner:writes"].stderr
    assert example_runs["runner:reads"].code == 0, example_runs["runner:reads"].stderr


@pytest.mark.parametrize(("name", "code"), _python_blocks(), ids=[n for n, _ in _python_blocks()])
def test_python_examples_run(name, code, example_runs):
    """Every Python example of the README and of the docs pages runs as written (in a scratch directory)."""
    r = example_runs[name]
    assert r.code == 0, f"example {name} failed (exit {r.code}):\n{code}\n{r.stderr[-2000:]}"


def _command_blocks() -> list[tuple[str, list[str]]]:
    """``(page:k, commands)`` for every ``bash`` block of docs/*.md made of ``kr16kin`` commands only."""
    out = []
    for page in PAGES[1:]:
        for k, block in enumerate(re.findall(r"```bash\n(.*?)```", page.read_text(), re.S)):
            lines = [ln.split("  #")[0].strip() for ln in block.splitlines() if ln.strip()]
            if lines and all(ln.startswith("kr16kin ") for ln in lines):
                out.append((f"{page.relative_to(ROOT)}:{k}", lines))
    return out


@pytest.mark.slow
@pytest.mark.parametrize(("name", "commands"), _command_blocks(), ids=[n for n, _ in _command_blocks()])
def test_docs_commands_run(name, commands, tmp_path, monkeypatch, capsys):
    """Every command block of the docs pages runs as written, in order, each exiting 0 (in a scratch
    directory; through ``kr16kin.cli.main`` in this process, which is what the console script calls)."""
    from kr16kin.cli import main

    monkeypatch.chdir(tmp_path)
    for cmd in commands:
        code = main(shlex.split(cmd)[1:])
        assert code == 0, f"{name}: {cmd} exited {code}:\n{capsys.readouterr().err[-2000:]}"


def test_docs_exit_code_table_is_the_cli_one():
    from kr16kin.cli.exits import Exit

    text = (ROOT / "docs" / "cli.md").read_text().split("## Exit codes", 1)[1].split("\n## ", 1)[0]
    assert {int(c) for c in re.findall(r"^\| (\d+) \|", text, re.M)} == {int(c) for c in Exit}


def test_docs_have_python_examples():
    """The split into docs/ kept the examples: each of these pages still has at least one."""
    names = {n.split(":")[0] for n, _ in _python_blocks()}
    for page in ("README.md", "docs/ik.md", "docs/bees.md", "docs/motion.md", "docs/accuracy.md",
                 "docs/viewer.md", "docs/other_arms.md"):
        assert page in names, page


@pytest.mark.parametrize("page", PAGES, ids=[str(p.relative_to(ROOT)) for p in PAGES])
def test_relative_links_resolve(page):
    """Every relative link and image of a page points at an existing file (anchors stripped)."""
    missing = []
    for target in re.findall(r"\]\(([^)\s]+)\)", page.read_text()):
        if re.match(r"[a-z]+:", target) or target.startswith("#"):
            continue
        if not (page.parent / target.split("#", 1)[0]).exists():
            missing.append(target)
    assert not missing, f"{page.name}: {missing}"


def test_readme_links_every_docs_page():
    """Each docs/*.md page is reachable from the README's documentation index."""
    readme = (ROOT / "README.md").read_text()
    orphans = [p.name for p in PAGES[1:] if f"](docs/{p.name})" not in readme]
    assert not orphans, orphans
