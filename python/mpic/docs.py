"""The README's parameter and log tables, generated from the field tables (Struct.FIELDS, the C++
definitions) and the log layout, so they cannot drift: ``python -m mpic.docs --write README.md`` rewrites
the generated blocks, ``--check README.md`` fails when they are stale (run by the tests)."""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

import numpy as np

from mpic._core import ControllerParameters, HalfSpace
from mpic.config import fmt

BEGIN = "<!-- BEGIN GENERATED {name}: python -m mpic.docs --write README.md -->"
END = "<!-- END GENERATED {name} -->"


def _default(field: dict) -> str:
    value, kind = field["default"], field["kind"]
    if kind == "enum":
        return f"`{value.name}`"
    if kind == "list":
        return "[]"
    if kind == "bool":
        return "true" if value else "false"
    if kind == "matrix":
        arr = np.asarray(value)
        return "I" if np.array_equal(arr, np.eye(arr.shape[0])) else fmt(arr.tolist())
    if kind == "vector":
        arr = np.asarray(value, dtype=float)
        if arr.size == 0:
            return "(none)"
        if arr.size == 6 and np.all(arr == arr[0]):
            return f"{fmt(float(arr[0]))} (each joint)"
        return fmt(arr.tolist())
    return fmt(value)


def _type(field: dict) -> str:
    kind = field["kind"]
    if kind == "enum":
        return " \\| ".join(f"`{n}`" for n in field["type"].__members__)
    if kind == "list":
        return f"list of {field['type'].__name__}"
    if kind in ("vector", "matrix"):
        shape = field["shape"]
        return "(n,)" if shape[0] < 0 else "(" + ", ".join(str(s) for s in shape) + (",)" if len(shape) == 1 else ")")
    return kind


def _structs(cls: type, path: str):
    """(dotted path, class) of cls and every struct below it, depth first."""
    yield path, cls
    for f in cls.FIELDS:
        if f["kind"] == "struct":
            yield from _structs(f["type"], f"{path}.{f['name']}" if path else f["name"])


def parameter_tables() -> str:
    out = []
    for path, cls in [*_structs(ControllerParameters, ""), ("…halfspaces[i]", HalfSpace)]:
        title = f"`{path}`" if path else "top level"
        out += [f"**{title}** — `{cls.__name__}`: {cls.__doc__.strip()}", "",
                "| field | type | default | unit | allowed | meaning |", "|---|---|---|---|---|---|"]
        for f in cls.FIELDS:
            if f["kind"] == "struct":
                continue
            allowed = (f["range"] or "").removeprefix("must be ").replace("|", "\\|")
            doc = f["doc"].replace("|", "\\|")
            out.append(f"| `{f['name']}` | {_type(f)} | {_default(f)} | {f['unit'] or '-'} | {allowed} | {doc} |")
        out.append("")
    return "\n".join(out).rstrip() + "\n"


def log_table() -> str:
    from mpic.sim.runner import CONTROLLER_LOG_FIELDS, PLANT_LOG_FIELDS, RUN_LOG_FIELDS

    out = ["| name | columns | unit | meaning | from |", "|---|---|---|---|---|"]
    for source, table in (("controller (`ControllerOutput.log_layout(n)`)", CONTROLLER_LOG_FIELDS),
                          ("plant / reference", PLANT_LOG_FIELDS), ("per run", RUN_LOG_FIELDS)):
        for name, (width, unit, doc) in table.items():
            out.append(f"| `{name}` | {width} | {unit} | {doc} | {source} |")
    return "\n".join(out) + "\n"


BLOCKS = {"parameters": parameter_tables, "log": log_table}


def render(text: str) -> str:
    for name, make in BLOCKS.items():
        begin, end = BEGIN.format(name=name), END.format(name=name)
        pattern = re.compile(re.escape(begin) + r"\n.*?" + re.escape(end), re.S)
        if not pattern.search(text):
            raise SystemExit(f"README: no generated block '{name}' ({begin} … {end})")
        block = f"{begin}\n{make()}{end}"
        text = pattern.sub(lambda _m, block=block: block, text)
    return text


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--write", type=Path, help="rewrite the generated blocks of this file")
    parser.add_argument("--check", type=Path, help="exit 1 when the generated blocks of this file are stale")
    args = parser.parse_args(argv)
    path = args.write or args.check
    if path is None:
        print(parameter_tables())
        return 0
    text = path.read_text()
    new = render(text)
    if args.write:
        path.write_text(new)
        return 0
    if new != text:
        print(f"{path}: generated tables are stale; run python -m mpic.docs --write {path}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
