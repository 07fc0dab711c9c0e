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


def _package_imports() -> tuple[dict[str, set[str]], list[str]]:
    """python/mpic's import graph (module → the package's modules it imports, at any depth of the file, type-only
    imports under `if TYPE_CHECKING:` aside) and every import of another module's private name."""
    import ast

    root = ROOT / "python"
    modules = {}
    for f in (root / "mpic").rglob("*.py"):
        parts = f.relative_to(root).with_suffix("").parts
        modules[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = f
    graph, private = {m: set() for m in modules}, []
    for name, f in modules.items():
        tree = ast.parse(f.read_text())
        typing_only = {id(n) for node in ast.walk(tree) if isinstance(node, ast.If)
                       and getattr(node.test, "id", None) == "TYPE_CHECKING" for n in ast.walk(node)}
        for node in ast.walk(tree):
            if id(node) in typing_only:
                continue
            if isinstance(node, ast.ImportFrom) and node.module and node.module.split(".")[0] == "mpic":
                if node.module in modules:
                    graph[name].add(node.module)
                for alias in node.names:
                    sub = f"{node.module}.{alias.name}"
                    if sub in modules:
                        graph[name].add(sub)
                    elif alias.name.startswith("_") and node.module != "mpic._core":
                        private.append(f"{name} imports {node.module}.{alias.name}")
            elif isinstance(node, ast.Import):
                graph[name].update(a.name for a in node.names if a.name in modules)
    return graph, private


def test_the_package_has_no_import_circle_and_no_private_cross_import():
    graph, private = _package_imports()
    assert len(graph) > 30
    circles, state = [], {}

    def visit(m, path):
        state[m] = "open"
        for n in sorted(graph[m]):
            if state.get(n) == "open":
                circles.append(" → ".join([*path[path.index(n):], n]))
            elif n not in state:
                visit(n, [*path, n])
        state[m] = "done"

    for m in sorted(graph):
        if m not in state:
            visit(m, [m])
    assert not circles, circles
    assert not private, private


def test_cpp_files_and_functions_are_short():
    # A file is big only where it is pure maths, and none over 600 lines; no function over 80 (lizard's count, from
    # the signature to the closing brace).
    import lizard

    files = tracked("*.cpp", "*.hpp")
    long_files = [f"{f.relative_to(ROOT)}: {n}" for f in files if (n := len(f.read_text().splitlines())) > 600]
    assert not long_files, long_files
    long_functions = [f"{f.relative_to(ROOT)}:{fn.start_line} {fn.name}: {fn.length} lines"
                      for f in files for fn in lizard.analyze_file(str(f)).function_list if fn.length > 80]
    assert not long_functions, long_functions
