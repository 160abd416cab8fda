"""Generated pages of the documentation: the parameter-file reference from ``SCHEMA``."""

from __future__ import annotations

import math
from pathlib import Path

from sphkit.io.params import PROBLEM_ARGS, SCHEMA


def _default(value) -> str:
    if value is None:
        return "(none)"
    if isinstance(value, float) and math.isinf(value):
        return "inf"
    return f"`{value!r}`" if isinstance(value, str) else f"`{value}`"


def write_parameter_table(path: Path) -> None:
    lines = []
    for section, keys in SCHEMA.items():
        lines += [f"### `[{section}]`", "", "| key | type | default | meaning |"]
        lines.append("|---|---|---|---|")
        for key, p in keys.items():
            doc = p.doc + (f" (one of {', '.join(map(str, p.choices))})" if p.choices else "")
            lines.append(f"| `{key}` | {p.kind.__name__} | {_default(p.default)} | {doc} |")
        lines.append("")
    lines += ["### Problem arguments in `[initial_conditions]`", ""]
    for problem, keys in PROBLEM_ARGS.items():
        args = ", ".join(f"`{k}` ({p.doc}, default {_default(p.default)})" for k, p in keys.items())
        lines.append(f'- `problem = "{problem}"`: {args}')
    path.parent.mkdir(parents=True, exist_ok=True)
    text = "\n".join(lines) + "\n"
    if not path.exists() or path.read_text() != text:
        path.write_text(text)
