"""Small helpers for the `repr` and `_repr_html_` of result objects (plain text and an HTML table)."""

from __future__ import annotations

import html
import textwrap

import numpy as np


def with_units(text: str, units: str) -> str:
    """A label with its units: ``text (units)``, or the text alone where the units are
    unknown ("") or it is a pure number ("1")."""
    return f"{text} ({units})" if units and units != "1" else text


def wrapped(text: str, width: int = 80) -> str:
    """`text` with each of its lines broken at spaces to at most `width` characters (a
    figure title naming a model file and all its parameters runs past the figure's edge)."""
    return "\n".join(textwrap.fill(line, width) if line else line for line in text.split("\n"))


def value_text(value, digits: int = 6) -> str:
    """A number as text; a small array as its values, a larger one as its shape and range."""
    if value is None:
        return "-"
    if isinstance(value, str):
        return value
    arr = np.asarray(value)
    if arr.ndim == 0:
        v = arr.item()
        if isinstance(v, bool) or not isinstance(v, (int, float, complex)):
            return str(v)
        return f"{v:.{digits}g}" if isinstance(v, (float, complex)) else str(v)
    if arr.size <= 6:
        return "[" + ", ".join(value_text(v, digits) for v in arr.ravel()) + "]"
    if np.issubdtype(arr.dtype, np.number) and not np.iscomplexobj(arr):
        finite = arr[np.isfinite(arr)] if np.issubdtype(arr.dtype, np.floating) else arr
        span = f" {finite.min():.{digits}g} .. {finite.max():.{digits}g}" if finite.size else ""
        return f"array{tuple(arr.shape)}{span}"
    return f"array{tuple(arr.shape)}"


def html_table(headers, rows, caption: str | None = None) -> str:
    """An HTML table of `rows` (each a sequence of cells, formatted with `value_text`) under `headers`."""
    esc = lambda v: html.escape(value_text(v))
    out = ["<table>"]
    if caption:
        out.append(f"<caption style='text-align:left'>{html.escape(caption)}</caption>")
    out.append("<thead><tr>" + "".join(f"<th>{html.escape(str(h))}</th>" for h in headers) + "</tr></thead>")
    out.append("<tbody>")
    for row in rows:
        out.append("<tr>" + "".join(f"<td>{esc(v)}</td>" for v in row) + "</tr>")
    out.append("</tbody></table>")
    return "\n".join(out)


def text_table(headers, rows) -> str:
    """The same table as aligned plain text."""
    cells = [[str(h) for h in headers]] + [[value_text(v) for v in row] for row in rows]
    widths = [max(len(r[i]) for r in cells) for i in range(len(headers))]
    # text columns (kind, label, verdict) to the left, numbers to the right
    left = [bool(rows) and all(isinstance(row[i], str) or row[i] is None for row in rows) for i in range(len(headers))]
    return "\n".join("  ".join(c.ljust(w) if lj else c.rjust(w) for c, w, lj in zip(r, widths, left)).rstrip()
                     for r in cells)
