"""The FMU's documentation, generated from its ports: the tables of docs/fmu.md and the FMU's own
``documentation/index.html`` (the FMI 2.0 location).

Build-time only (``build_fmu.py``; not shipped in the FMU). Both documents are rendered from
:mod:`nonconvex_ismpc_fmu_ports`, so neither repeats the interface by hand: docs/fmu.md holds
each table between ``<!-- ports:NAME -->`` and ``<!-- /ports:NAME -->`` markers
(:func:`update_markdown` rewrites them, ``build_fmu.py --doc-table``); index.html has the same
tables, plus the prose sections of docs/fmu.md on errors and use (:data:`HTML_SECTIONS`), converted
by a small Markdown subset (:func:`markdown_html`: the constructs docs/fmu.md uses).
"""

from __future__ import annotations

import html
import re
from enum import IntEnum
from typing import Iterable

from fmu_src import nonconvex_ismpc_fmu_ports as ports
from fmu_src.nonconvex_ismpc_fmu_ports import Port

FMI_TYPE = {float: "Real", int: "Integer", bool: "Boolean", str: "String"}
#: sections of docs/fmu.md copied into index.html (by their ``## `` heading)
HTML_SECTIONS = ("Timing semantics", "Errors and status codes", "Using it")


def start_text(port: Port) -> str:
    """The start value as the model description writes it (shortest round-trip float)."""
    v = port.start
    if v is None:
        return ""
    if port.type is bool:
        return "true" if v else "false"
    if port.type is str:
        return f'"{v}"'
    return repr(float(v)) if port.type is float else str(v)


def range_text(port: Port) -> str:
    r = port.range
    return "" if r is None else f"[{r.lo:g}, {r.hi:g}]"


def _row(cells: Iterable[str]) -> str:
    return "| " + " | ".join(cells) + " |"


def _table(head: list[str], rows: list[list[str]]) -> str:
    return "\n".join([_row(head), _row("---" for _ in head), *map(_row, rows)])


def variables_table(group: tuple[Port, ...]) -> str:
    """| name | type | unit | start | range | meaning | (outputs: no start, no range)."""
    if group and group[0].causality == "output":
        return _table(["name", "type", "unit", "meaning"],
                      [[f"`{p.name}`", FMI_TYPE[p.type], p.unit or "-", p.description] for p in group])
    return _table(["name", "type", "unit", "start", "range", "meaning"],
                  [[f"`{p.name}`", FMI_TYPE[p.type], p.unit or "-", start_text(p), range_text(p) or "-", p.description]
                   for p in group])


def _enums() -> dict[type[IntEnum], list[str]]:
    """code enum -> the outputs that use it, in output order."""
    out: dict[type[IntEnum], list[str]] = {}
    for name, enum in ports.CODES.items():
        out.setdefault(enum, []).append(name)
    return out


def codes_table() -> str:
    return _table(["output", "codes", "enum"],
                  [[", ".join(f"`{n}`" for n in names), ports.code_list(enum), f"`{enum.__name__}`"]
                   for enum, names in _enums().items()])


def limits_table() -> str:
    """Every range, the obstacle inputs once as ``obstacleN_*``, and the bounds that are not a
    variable's range (plan file, horizon samples)."""
    rows: dict[str, list[str]] = {}
    for p in ports.PARAMETERS + ports.INPUTS:
        if p.range is not None:
            name = re.sub(r"^obstacle\d+_", "obstacleN_", p.name)
            rows.setdefault(name, [f"`{name}`", range_text(p), p.unit or "-", p.range.why])
    r = ports.POSITION
    extra = [
        ["footsteps of `plan_file`", f"at most {ports.MAX_PLAN_STEPS}", "-", "plan size"],
        ["`plan_file` footstep / feet x, y", f"[{r.lo:g}, {r.hi:g}]", "m", r.why],
        ["`plan_file`", f"a regular file of at most {ports.MAX_PLAN_FILE_BYTES} bytes", "-",
         "a FIFO or device would block the host"],
        ["`preview_horizon / sampling_time`, `control_horizon / sampling_time`",
         f"at most {ports.MAX_HORIZON_SAMPLES}", "samples", "QP size, solved every sample"],
    ]
    return _table(["variable", "accepted range", "unit", "why"], [*rows.values(), *extra])


def blocks() -> dict[str, str]:
    """Generated block name -> Markdown."""
    return {
        "parameters": f"{len(ports.PARAMETERS)} parameters.\n\n" + variables_table(ports.PARAMETERS),
        "inputs": f"{len(ports.INPUTS)} inputs.\n\n" + variables_table(ports.INPUTS),
        "outputs": f"{len(ports.OUTPUTS)} outputs.\n\n" + variables_table(ports.OUTPUTS),
        "codes": codes_table(),
        "limits": limits_table(),
    }


_BLOCK = re.compile(r"(<!-- ports:(\w+) -->\n)(.*?)(<!-- /ports:\2 -->)", re.DOTALL)


def update_markdown(text: str) -> str:
    """``text`` with every generated block replaced by its current content (raises ValueError
    naming a marker without its block)."""
    gen = blocks()
    seen = set()

    def fill(m: re.Match) -> str:
        name = m.group(2)
        if name not in gen:
            raise ValueError(f"docs/fmu.md: unknown generated block <!-- ports:{name} --> (known: {sorted(gen)})")
        seen.add(name)
        return m.group(1) + gen[name] + "\n" + m.group(4)

    out = _BLOCK.sub(fill, text)
    if seen != set(gen):
        raise ValueError(f"docs/fmu.md lacks the generated blocks {sorted(set(gen) - seen)}: add "
                         f"'<!-- ports:NAME -->' and '<!-- /ports:NAME -->' lines where each belongs")
    return out


# ---------------------------------------------------------------------------
# index.html
# ---------------------------------------------------------------------------
def _inline(text: str) -> str:
    """Escaped text with `code`, **bold**, *emphasis* and [links](url)."""
    parts = re.split(r"(`[^`]*`)", text)
    out = []
    for part in parts:
        if part.startswith("`") and part.endswith("`") and len(part) > 1:
            out.append(f"<code>{html.escape(part[1:-1])}</code>")
            continue
        s = html.escape(part, quote=False)
        s = re.sub(r"\*\*(.+?)\*\*", r"<b>\1</b>", s)
        s = re.sub(r"(?<![\w*])\*(?!\s)(.+?)(?<!\s)\*(?![\w*])", r"<i>\1</i>", s)
        s = re.sub(r"\[([^\]]+)\]\(([^)\s]+)\)", lambda m: f'<a href="{m.group(2)}">{m.group(1)}</a>', s)
        out.append(s)
    return "".join(out)


def _cells(line: str) -> list[str]:
    return [c.strip() for c in re.split(r"(?<!\\)\|", line.strip().strip("|"))]


def markdown_html(text: str) -> str:
    """HTML of the Markdown subset docs/fmu.md uses: headings, paragraphs, ``*``/``-`` lists,
    fenced code, pipe tables, inline code, bold, emphasis, links."""
    lines, out, i = text.splitlines(), [], 0
    while i < len(lines):
        line = lines[i]
        if line.startswith("```"):
            j = i + 1
            while j < len(lines) and not lines[j].startswith("```"):
                j += 1
            out.append("<pre><code>" + html.escape("\n".join(lines[i + 1:j])) + "</code></pre>")
            i = j + 1
        elif line.startswith("#"):
            level = len(line) - len(line.lstrip("#"))
            out.append(f"<h{level}>{_inline(line[level:].strip())}</h{level}>")
            i += 1
        elif line.startswith("|"):
            rows = []
            while i < len(lines) and lines[i].startswith("|"):
                rows.append(_cells(lines[i]))
                i += 1
            body = [r for r in rows[1:] if not all(set(c) <= set("-: ") for c in r)]
            out.append("<table><tr>" + "".join(f"<th>{_inline(c)}</th>" for c in rows[0]) + "</tr>"
                       + "".join("<tr>" + "".join(f"<td>{_inline(c)}</td>" for c in r) + "</tr>" for r in body)
                       + "</table>")
        elif re.match(r"[*-] ", line):
            items = []
            while i < len(lines) and (re.match(r"[*-] ", lines[i]) or (lines[i].startswith("  ") and items)):
                if re.match(r"[*-] ", lines[i]):
                    items.append(lines[i][2:].strip())
                else:
                    items[-1] += " " + lines[i].strip()
                i += 1
            out.append("<ul>" + "".join(f"<li>{_inline(t)}</li>" for t in items) + "</ul>")
        elif not line.strip() or line.startswith("<!--"):
            i += 1
        else:
            para = []
            while i < len(lines) and lines[i].strip() and not re.match(r"(#|\||```|[*-] |<!--)", lines[i]):
                para.append(lines[i].strip())
                i += 1
            out.append(f"<p>{_inline(' '.join(para))}</p>")
    return "\n".join(out)


def sections(markdown: str, titles: Iterable[str]) -> str:
    """The ``## title`` sections of ``markdown`` (up to the next ``## ``), in the order given;
    raises ValueError naming a missing one."""
    out = []
    for title in titles:
        m = re.search(rf"^## {re.escape(title)}\n(.*?)(?=^## |\Z)", markdown, re.MULTILINE | re.DOTALL)
        if m is None:
            raise ValueError(f"docs/fmu.md has no section '## {title}' (fmu_docs.HTML_SECTIONS)")
        out.append(f"## {title}\n{m.group(1)}")
    return "\n".join(out)


_STYLE = ("body{font-family:sans-serif;max-width:70em;margin:2em auto;padding:0 1em;line-height:1.4}"
          "table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #bbb;padding:.2em .5em;"
          "vertical-align:top;text-align:left}code{background:#f3f3f3}pre{background:#f3f3f3;padding:.5em;"
          "overflow-x:auto}")


def index_html(fmu_markdown: str) -> str:
    """documentation/index.html: the interface tables and codes, the limits, and docs/fmu.md's
    sections on timing, errors and use (self-contained: no script, no external asset)."""
    gen = blocks()
    md = "\n\n".join([
        f"# {ports.MODEL} {ports.VERSION}", ports.DESCRIPTION,
        "An FMI 2.0 co-simulation FMU. Real variables are SI (units below); parameters are fixed "
        "(set before `fmi2ExitInitializationMode`), inputs and outputs are exchanged every communication step.",
        "## Parameters", gen["parameters"], "## Inputs", gen["inputs"], "## Outputs", gen["outputs"],
        "## Codes of the Integer outputs", gen["codes"], "## Limits",
        "Values outside these ranges are rejected naming the variable (parameters at "
        "`fmi2ExitInitializationMode`, inputs at `fmi2DoStep`; see *Errors and status codes*).", gen["limits"],
        sections(fmu_markdown, HTML_SECTIONS),
    ])
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<title>{html.escape(ports.MODEL)}</title><style>{_STYLE}</style></head><body>\n"
            + markdown_html(md) + "\n</body></html>\n")
