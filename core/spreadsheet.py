"""Cells a spreadsheet will not run, in CSV files any spreadsheet opens: the toolkit's CSV files
are opened by people, in locales whose separator is `,`, `;` or a tab.

A cell that starts with `=`, `+`, `-`, `@`, a tab or a carriage return is a formula to Excel,
LibreOffice and Google Sheets ("CSV injection"): a participant's impression or id such as
`=HYPERLINK(...)` would run on the experimenter's machine. Such a cell is written with a leading
`'` (which spreadsheets show as text, and hide); a plain number (`-1.5`) is left as it is. A
spreadsheet reading the file with another separator than it was written with (`;` in
comma-decimal locales) starts a cell after each `;` or tab inside a cell, and a broken line after
each line break: so each piece of a cell after a `,`, `;`, tab, CR or LF that starts with `=`, `+`,
`-` or `@` gets the `'` too, a number as well (`fine;=1+1` is written `fine;'=1+1`, `1;-2` as
`1;'-2`: read with `;`, the piece runs on past the cell's end to the next `;`). The rule is
reversible: a cell, or a piece, that already starts with `'` and one of those characters gets one
more, and the toolkit's readers take exactly one off, so every value comes back as it was.

The files are written by one writer (`csv_text`, `write_csv`): RFC 4180 line ends (CRLF), and a
cell quoted when it holds a quote or a separator of any common locale (`,` `;` tab) or a line
break (a lone CR too), so every reader splits the rows where they were written.

>>> spreadsheet_safe("=1+1"), spreadsheet_safe("-2.5"), spreadsheet_unsafe(spreadsheet_safe("'=x"))
("'=1+1", '-2.5', "'=x")
>>> spreadsheet_safe("fine;=1+1"), spreadsheet_unsafe("fine;'=1+1")
("fine;'=1+1", 'fine;=1+1')
>>> csv_text(["a", "b"], [{"a": "x;y", "b": 'say "hi"\\r'}])
'a,b\\r\\n"x;y","say ""hi""\\r"\\r\\n'
"""

from __future__ import annotations

import math
import re
from pathlib import Path

RISKY = ("=", "+", "-", "@", "\t", "\r")  # a cell starting with one is a formula
SEPARATORS = ",;\t\r\n"  # where a spreadsheet may start a cell (or a line) inside one of ours
_NUMBER = re.compile(r"[+-]?\d+(\.\d+)?([eE][+-]?\d+)?")
_SEPARATOR = f"[{re.escape(SEPARATORS)}]"
# a piece after a separator that may need a mark (after any quotes: a reader may take them as its quoting)
_PIECE = re.compile(rf"(?<={_SEPARATOR})(\"*)([=+@'-][^{re.escape(SEPARATORS)}]*)")
_MARKED_PIECE = re.compile(rf"(?<={_SEPARATOR})(\"*)'(?=[=+@'-])")
_QUOTED = re.compile(f'[{re.escape(SEPARATORS)}"]')  # a cell holding one of these is quoted


def _mark_piece(found) -> str:
    quotes, piece = found.groups()
    if piece[0] == "'":
        return quotes + ("'" + piece if piece[1:2] in ("=", "+", "-", "@", "'") else piece)
    return quotes + "'" + piece  # a number too: read with another separator, the cell runs on past our `,`


def spreadsheet_safe(cell):
    """The cell as written: a leading `'` where a spreadsheet would run it, and one before each
    such piece after a separator (see the module)."""
    if not isinstance(cell, str) or not cell:
        return cell
    risky = cell.startswith(RISKY) and not _NUMBER.fullmatch(cell)
    if risky or (cell.startswith("'") and cell[1:].startswith(RISKY + ("'",))):
        cell = "'" + cell
    return _PIECE.sub(_mark_piece, cell) if _QUOTED.search(cell) else cell


_MARKED = frozenset(RISKY + ("'",))


def spreadsheet_unsafe(cell):
    """The value of a cell `spreadsheet_safe` wrote."""
    if not isinstance(cell, str):
        return cell
    if cell[:1] == "'" and cell[1:2] in _MARKED:
        cell = cell[1:]
    return _MARKED_PIECE.sub(r"\1", cell) if "'" in cell else cell


def spreadsheet_safe_row(row: dict) -> dict:
    return {k: spreadsheet_safe(v) for k, v in row.items()}


def spreadsheet_unsafe_row(row: dict) -> dict:
    marked = [k for k, v in row.items() if v and "'" in v]  # rare: the rest is left as it is
    if marked:
        row = dict(row)
        for k in marked:
            row[k] = spreadsheet_unsafe(row[k])
    return row


def spreadsheet_safe_table(table):
    """An arrow table with each text column's cells made safe (numbers and flags are left); each
    distinct value looked at once, as the responses table holds hundreds of thousands of cells
    and a column repeats few values (13 items, one id per 130 rows)."""
    import pyarrow as pa
    import pyarrow.compute as pc

    def safe(column):
        if not (pa.types.is_string(column.type) or pa.types.is_large_string(column.type)):
            return column
        encoded = column.combine_chunks().dictionary_encode() if isinstance(column, pa.ChunkedArray) else \
            column.dictionary_encode()
        values = pa.array([spreadsheet_safe(v) for v in encoded.dictionary.to_pylist()], type=column.type)
        return pc.take(values, encoded.indices)

    return pa.table([safe(c) for c in table.columns], names=table.column_names)


def _cell(value) -> str:
    """A value as one CSV cell: text as it is, a missing value empty, quoted where it must be."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return ""
    text = value if isinstance(value, str) else str(value)
    return '"' + text.replace('"', '""') + '"' if _QUOTED.search(text) else text


def csv_line(cells) -> str:
    """One record: its cells quoted where they must be, CRLF at the end."""
    return ",".join(map(_cell, cells)) + "\r\n"


def csv_text(columns: list[str], rows, safe: bool = True, header: bool = True) -> str:
    """A CSV file's text: `columns` as its header (unless `header` is False), then `rows` (dicts;
    a key not in `columns` is left out, a missing one empty), every cell made safe for a
    spreadsheet unless `safe` is False (text no spreadsheet opens, such as a page's base64)."""
    lines = [csv_line(columns)] if header else []
    for row in rows:
        lines.append(csv_line(spreadsheet_safe(row.get(c)) if safe else row.get(c) for c in columns))
    return "".join(lines)


def write_csv(path: str | Path, columns: list[str], rows, safe: bool = True) -> Path:
    """`csv_text` written to `path` (plain; the callers write it under a temporary name)."""
    Path(path).write_text(csv_text(columns, rows, safe), encoding="utf-8", newline="")
    return Path(path)

