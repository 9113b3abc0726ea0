"""Cells a spreadsheet will not run: the toolkit's CSV files are opened by people.

A cell that starts with `=`, `+`, `-`, `@`, a tab or a carriage return is a formula to Excel,
LibreOffice and Google Sheets ("CSV injection"): a participant's impression or id such as
`=HYPERLINK(...)` would run on the experimenter's machine. Such a cell is written with a leading
`'` (which spreadsheets show as text, and hide); a plain number (`-1.5`) is left as it is. The
rule is reversible: a cell that already starts with `'` and one of those characters gets one
more, and the toolkit's readers take exactly one off, so every value comes back as it was.

>>> spreadsheet_safe("=1+1"), spreadsheet_safe("-2.5"), spreadsheet_unsafe(spreadsheet_safe("'=x"))
("'=1+1", '-2.5', "'=x")
"""

from __future__ import annotations

import re

RISKY = ("=", "+", "-", "@", "\t", "\r")
_NUMBER = re.compile(r"[+-]?\d+(\.\d+)?([eE][+-]?\d+)?")


def spreadsheet_safe(cell):
    """The cell as written: a leading `'` where a spreadsheet would run it (see the module)."""
    if not isinstance(cell, str) or not cell:
        return cell
    risky = cell.startswith(RISKY) and not _NUMBER.fullmatch(cell)
    return "'" + cell if risky or (cell.startswith("'") and cell[1:].startswith(RISKY + ("'",))) else cell


_MARKED = frozenset(RISKY + ("'",))


def spreadsheet_unsafe(cell):
    """The value of a cell `spreadsheet_safe` wrote."""
    if isinstance(cell, str) and cell[:1] == "'" and cell[1:2] in _MARKED:
        return cell[1:]
    return cell


def spreadsheet_safe_row(row: dict) -> dict:
    return {k: spreadsheet_safe(v) for k, v in row.items()}


def spreadsheet_unsafe_row(row: dict) -> dict:
    marked = [k for k, v in row.items() if v and v[0] == "'"]  # rare: the rest is left as it is
    if marked:
        row = dict(row)
        for k in marked:
            row[k] = spreadsheet_unsafe(row[k])
    return row


def spreadsheet_safe_table(table):
    """An arrow table with each text column's cells made safe (numbers and flags are left);
    vectorised, as the responses table holds hundreds of thousands of cells."""
    import pyarrow as pa
    import pyarrow.compute as pc

    def safe(column):
        if not (pa.types.is_string(column.type) or pa.types.is_large_string(column.type)):
            return column
        # a column repeats few values (13 items, one id per 130 rows): each distinct one is looked at once
        encoded = column.combine_chunks().dictionary_encode() if isinstance(column, pa.ChunkedArray) else \
            column.dictionary_encode()
        return pc.take(safe_values(encoded.dictionary), encoded.indices)

    def safe_values(column):
        risky = pc.and_(pc.match_substring_regex(column, "^[=+@\t\r-]"),
                        pc.invert(pc.match_substring_regex(column, "^" + _NUMBER.pattern + "$")))
        quoted = pc.match_substring_regex(column, "^'[=+@\t\r'-]")
        marked = pc.fill_null(pc.or_(risky, quoted), False)
        return pc.if_else(marked, pc.binary_join_element_wise("'", column, ""), column)

    return pa.table([safe(c) for c in table.columns], names=table.column_names)
