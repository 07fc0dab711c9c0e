"""Examples run as tests; the code is formatted (clang-format) and linted (ruff)."""

import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("example", sorted((ROOT / "examples").glob("[0-9][0-9]_*.py")), ids=lambda p: p.name)
def test_python_example_runs(example):
    subprocess.run([sys.executable, str(example)], check=True, cwd=ROOT, timeout=600)


def test_readme_example_runs(tmp_path):
    text = (ROOT / "README.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert blocks, "README has a Python example"
    for i, block in enumerate(blocks):
        script = tmp_path / f"readme_{i}.py"
        script.write_text(block)
        subprocess.run([sys.executable, str(script)], check=True, cwd=tmp_path, timeout=600)


def tracked(*patterns):
    out = subprocess.run(["git", "ls-files", *patterns], cwd=ROOT, capture_output=True, text=True, check=True)
    return [ROOT / f for f in out.stdout.split()]


def test_cpp_is_clang_formatted():
    exe = shutil.which("clang-format")
    if exe is None:
        pytest.fail("clang-format is not installed (make sysdeps installs it)")
    files = tracked("*.cpp", "*.hpp")
    assert files
    res = subprocess.run([exe, "--dry-run", "-Werror", *map(str, files)], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr[:3000]


def test_python_passes_ruff():
    res = subprocess.run([sys.executable, "-m", "ruff", "check", "python", "tests", "examples", "benchmarks"],
                         cwd=ROOT, capture_output=True, text=True)
    assert res.returncode == 0, res.stdout[:3000]


def test_readme_tables_are_generated_and_current():
    from mpic.docs import main

    assert main(["--check", str(ROOT / "README.md")]) == 0, "run: python -m mpic.docs --write README.md"
