"""The tidy responses table and one score per rating.

Responses: one row per answered item, with at least the columns of `REQUIRED_COLUMNS` (the study's
ingestion also writes `position`, `flipped`, `batch` and `assignment`). A *rating* is one
participant's answers about one stimulus (sentence x method); its index score is the mean of that
index's items, the dependent variable of the paper's ANOVA. What the analysis needs to know of the
study (its scale, the methods' order and labels) it is given as arguments: `gesture-study analyze`
takes them from the `study.json` ingestion writes beside the responses (`read_study`).
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from pathlib import Path

import pandas as pd

from analysis.errors import AnalysisError  # noqa: F401 - re-exported

__all__ = [  # what `analysis` offers of this module
    "StudyRecord", "check_responses", "index_scores", "method_order", "read_responses", "read_study"]

REQUIRED_COLUMNS = ("participant", "sentence_id", "method", "index", "item", "score")
RATING = ["participant", "sentence_id", "method"]  # the columns that identify one rating


def require_columns(data: pd.DataFrame, columns, purpose: str) -> None:
    """A one-line AnalysisError naming the columns `purpose` needs and the data lacks."""
    missing = [c for c in columns if c not in data.columns]
    if missing:
        raise AnalysisError(f"missing column(s) {', '.join(map(str, missing))} for {purpose}; "
                            f"the data has {', '.join(map(str, data.columns))}")


def read_responses(path: str | Path, design: str = "likert") -> pd.DataFrame:
    """Read a tidy responses table (CSV or Parquet) and check it (a side-by-side `design`'s table
    is checked by its analysis, `analysis.design_report`)."""
    path = Path(path)
    if not path.exists():
        raise AnalysisError(f"{path}: no such file; give the tidy responses table (CSV or Parquet)")
    try:
        data = pd.read_parquet(path) if path.suffix.lower() in (".parquet", ".pq") else _spreadsheet_text(pd.read_csv(path))
    except Exception as err:  # noqa: BLE001 - any reader failure is the file's fault here
        raise AnalysisError(f"{path}: cannot read it as {'Parquet' if path.suffix == '.parquet' else 'CSV'} "
                            f"({str(err).splitlines()[0] if str(err) else type(err).__name__})") from err
    return check_responses(data, str(path)) if design == "likert" else data


def _spreadsheet_text(data: pd.DataFrame) -> pd.DataFrame:
    """The text of a CSV the toolkit wrote, its cells as they were: a cell a spreadsheet would run
    as a formula (`=...`, `-x`, also after a separator inside the cell) was written with one `'`
    before it, taken off here (the rule of `core.spreadsheet`, repeated: the analysis imports
    nothing of the toolkit)."""
    for column in data.columns:
        text = data[column]
        if not pd.api.types.is_string_dtype(text):
            continue
        marked = text.str.match(r"'[=+@\t\r'-]", na=False)
        data.loc[marked, column] = text[marked].str[1:]
        inner = data[column].str.contains("'", regex=False, na=False)  # a piece after a separator, marked
        data.loc[inner, column] = data.loc[inner, column].str.replace(r"(?<=[,;\t\r\n])(\"*)'(?=[=+@'-])", r"\1",
                                                                      regex=True)
    return data


_NUMBER = r"[+-]?\d+(\.\d+)?([eE][+-]?\d+)?"


def _mark_piece(found) -> str:
    quotes, piece = found.group(1), found.group(2)
    if piece[0] == "'":
        return quotes + ("'" + piece if piece[1:2] in ("=", "+", "-", "@", "'") else piece)
    return quotes + "'" + piece  # a number too: read with another separator, the cell runs on past our `,`


def spreadsheet_csv(table: pd.DataFrame) -> str:
    """A table as a CSV any spreadsheet opens safely, the toolkit's way (`core.spreadsheet`,
    repeated: the analysis imports nothing of the toolkit): CRLF line ends, every text cell
    quoted, a `'` before a cell or a piece after a separator a spreadsheet would run."""
    import csv

    out = table.copy()
    for column in out.columns:
        text = out[column]
        if not (pd.api.types.is_string_dtype(text) or text.dtype == object):
            continue
        strings = text.map(lambda v: isinstance(v, str))
        cells = text[strings].astype(str)
        start = (cells.str.match(r"[=+@\t\r-]") & ~cells.str.fullmatch(_NUMBER)) | cells.str.match(r"'[=+@\t\r'-]")
        cells = cells.where(~start, "'" + cells)
        cells = cells.str.replace(r"(?<=[,;\t\r\n])(\"*)([=+@'-][^,;\t\r\n]*)", _mark_piece, regex=True)
        out[column] = text.astype(object).where(~strings, cells)
    return out.to_csv(index=False, lineterminator="\r\n", quoting=csv.QUOTE_NONNUMERIC)


def check_responses(data: pd.DataFrame, source: str = "responses", scale: tuple[float, float] | None = None) -> pd.DataFrame:
    """The table with its required columns present, no empty keys, each item of a rating answered
    once, and every score a finite number (or empty: an item not answered), inside `scale` (the
    lowest and highest answer) when it is given. Anything else is refused in one line naming the
    first row at fault."""
    missing = [c for c in REQUIRED_COLUMNS if c not in data.columns]
    if missing:
        raise AnalysisError(f"{source}: missing column(s) {', '.join(missing)}; the tidy responses table needs "
                            f"{', '.join(REQUIRED_COLUMNS)}")
    if len(data) == 0:
        raise AnalysisError(f"{source}: no responses in it")
    scores = numeric_scores(data["score"], f"{source}: score")
    if scale is not None:
        low, high = scale
        outside = (scores < low) | (scores > high)
        if outside.any():
            rows = list(data.index[outside])
            shown = ", ".join(f"row {r} ({float(scores[r]):g})" for r in rows[:5]) + (" ..." if len(rows) > 5 else "")
            raise AnalysisError(f"{source}: {len(rows)} score(s) outside the scale {low:g}-{high:g}: {shown}; "
                                "fix them, or give the study's scale (scale=(LOW, HIGH); --scale LOW HIGH on the "
                                "command line)")
    keys = list(RATING) + ["index", "item"]
    empty = data[keys].isna().any(axis=1)
    if empty.any():
        raise AnalysisError(f"{source}: row {empty.idxmax()} has an empty participant, sentence_id, method, "
                            "index or item; fill or drop it")
    repeated = data.duplicated(keys)
    if repeated.any():
        at = int(repeated.to_numpy().argmax())
        key = data[keys].iloc[at]
        first = int((data[keys].to_numpy() == key.to_numpy()).all(axis=1).argmax())
        raise AnalysisError(f"{source}: row {data.index[at]} repeats an answer: participant {_shown(key['participant'])}, "
                            f"sentence {_shown(key['sentence_id'])}, method {_shown(key['method'])}, item "
                            f"{_shown(key['item'])} (first at row {data.index[first]}); each item of a rating is "
                            "answered once: drop the duplicates (drop_duplicates on those columns) or find why "
                            "the rows repeat")
    if data["score"].dtype.kind in "iuf":  # already numbers: no copy (the analysis checks a table several times)
        return data
    data = data.copy()
    data["score"] = scores
    return data


def _shown(value) -> str:
    """A cell as a person reads it: `True`, `inf`, `'x'` (not numpy's `np.True_`)."""
    return repr(value.item() if hasattr(value, "item") else value)


def numeric_scores(values: pd.Series, what: str = "score") -> pd.Series:
    """`values` as finite numbers (floats; empty stays NaN), else a one-line AnalysisError naming
    the first row: text, a yes/no (boolean) value and an infinite number are not answers.

    >>> numeric_scores(pd.Series(["3", 4, None])).tolist()
    [3.0, 4.0, nan]
    """
    import numpy as np

    kinds = values.map(type) if values.dtype == object else None
    if values.dtype == bool or (kinds is not None and kinds.isin([bool, np.bool_]).any()):
        row = values.index[0] if values.dtype == bool else kinds.index[kinds.isin([bool, np.bool_]).to_numpy().argmax()]
        raise AnalysisError(f"{what} {_shown(values[row])} (row {row}) is a yes/no value, not an answer on the scale; "
                            "give the answers as numbers")
    numbers = pd.to_numeric(values, errors="coerce").astype(float)
    text = numbers.isna() & values.notna()
    if text.any():
        row = values.index[text.to_numpy().argmax()]
        raise AnalysisError(f"{what} {_shown(values[row])} (row {row}) is not a number")
    infinite = np.isinf(numbers.to_numpy())
    if infinite.any():
        row = values.index[infinite.argmax()]
        raise AnalysisError(f"{what} {_shown(values[row])} (row {row}) is not a finite number; an answer is a point "
                            "of the scale, or empty when not given")
    return numbers


def index_scores(responses: pd.DataFrame) -> pd.DataFrame:
    """One row per rating and index: the mean of the index's answered items (missing items skipped).

    >>> r = pd.DataFrame({"participant": ["p1"] * 4, "sentence_id": ["s1"] * 4, "method": ["proposed"] * 4,
    ...                   "index": ["likeability"] * 2 + ["correlation"] * 2, "item": ["a", "b", "c", "d"],
    ...                   "score": [4, 5, 2, 3]})
    >>> index_scores(r)[["index", "score", "n_items"]].to_dict("records")
    [{'index': 'correlation', 'score': 2.5, 'n_items': 2}, {'index': 'likeability', 'score': 4.5, 'n_items': 2}]
    """
    data = check_responses(responses)
    grouped = data.groupby(RATING + ["index"], sort=True, observed=True)["score"]
    out = grouped.agg(score="mean", n_items="count").reset_index()
    out = out[out["n_items"] > 0].reset_index(drop=True)
    return out[["participant", "sentence_id", "method", "index", "score", "n_items"]]


def method_order(values, order=None) -> list:
    """The methods present: those of `order` first, in its order (the study's), then the others in
    the order they first appear.

    >>> method_order(["b", "a", "c", "a"]), method_order(["b", "a", "c"], order=["c", "a"])
    (['b', 'a', 'c'], ['c', 'a', 'b'])
    """
    present = list(pd.unique(pd.Series(values)))
    first = [m for m in (order or []) if m in present]
    return first + [m for m in present if m not in first]


STUDY_RECORD = "study.json"  # beside the responses
STUDY_RECORD_VERSION = 2  # 1: the records written before they said their version


@dataclass(frozen=True)
class StudyRecord:
    """What ingestion records of a study beside its responses (`responses/study.json`), under the
    same names in the file and here; `read_study` reads it, `analyze(study=...)` takes it.

    >>> record = StudyRecord(design="pairwise", methods=("proposed", "random"), reference="proposed")
    >>> record.options()["order"], record.options()["design"]
    (['proposed', 'random'], 'pairwise')
    """

    study: str = ""  # the study file's name
    design: str = "likert"
    scale: tuple[float, float] | None = None  # the lowest and highest answer
    methods: tuple[str, ...] | None = None  # in the study's order
    method_labels: dict[str, str] = field(default_factory=dict)
    method_colours: dict[str, str] = field(default_factory=dict)
    reference: str = "proposed"  # the method the others are compared with
    indexes: tuple[str, ...] | None = None  # in the study's order
    index_names: dict[str, str] = field(default_factory=dict)
    extra: dict = field(default_factory=dict)  # a design's own values (the parallel design's bands, ...)
    version: int = STUDY_RECORD_VERSION

    def options(self) -> dict:
        """The record as `analyze`'s keyword arguments."""
        return {"design": self.design, "scale": self.scale, "order": list(self.methods) if self.methods else None,
                "labels": dict(self.method_labels), "colours": dict(self.method_colours), "reference": self.reference,
                "indexes": list(self.indexes) if self.indexes else None, "index_names": dict(self.index_names)}


def study_options(study: StudyRecord | None, **given) -> dict:
    """`given` (the keyword arguments `analyze` or `figure6` was called with), each one left None
    taken from the study's record (`StudyRecord.options`): a value given on its own wins.

    >>> study_options(StudyRecord(methods=("a", "b")), order=None, reference="b")
    {'order': ['a', 'b'], 'reference': 'b'}
    """
    known = study.options() if study is not None else {}
    return {key: value if value is not None else known.get(key) for key, value in given.items()}


def read_study(folder: str | Path) -> StudyRecord | None:
    """The study record ingestion wrote beside its responses (`study.json`; None when there is
    none), of this version or an earlier one; an `AnalysisError` when it cannot be read.

    >>> read_study("no-such-folder") is None
    True
    """
    import json

    path = Path(folder) / STUDY_RECORD
    if not path.is_file():
        return None
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
        if not isinstance(data, dict):
            raise ValueError("not a JSON object")
        version = data.get("version", 1)
        if not isinstance(version, int) or version > STUDY_RECORD_VERSION:
            raise ValueError(f"version {version!r}, newer than this toolkit's {STUDY_RECORD_VERSION}: update it")
        scale = data.get("scale")
        if scale is not None and not (len(scale) == 2 and all(isinstance(x, (int, float)) for x in scale)):
            raise ValueError(f"scale {scale!r} is not [lowest, highest]")
        for key in ("methods", "indexes"):
            if data.get(key) is not None and not isinstance(data[key], list):
                raise ValueError(f"{key} is not a list")
        if not isinstance(data.get("design", "likert"), str):
            raise ValueError("design is not a name")
        for key in ("method_labels", "method_colours", "index_names"):
            if data.get(key) is not None and not isinstance(data[key], dict):
                raise ValueError(f"{key} is not an object")
        known = {f.name for f in fields(StudyRecord)}
        return StudyRecord(study=str(data.get("study", "")), design=data.get("design") or "likert",
                           scale=tuple(scale) if scale else None,
                           methods=tuple(data["methods"]) if data.get("methods") else None,
                           method_labels=dict(data.get("method_labels") or {}),
                           method_colours=dict(data.get("method_colours") or {}),
                           reference=data.get("reference") or "proposed",
                           indexes=tuple(data["indexes"]) if data.get("indexes") else None,
                           index_names=dict(data.get("index_names") or {}),
                           extra={k: v for k, v in data.items() if k not in known},
                           version=STUDY_RECORD_VERSION)
    except (OSError, ValueError, TypeError, AttributeError) as err:
        raise AnalysisError(f"{path}: not a readable study record ({err}); ingest the results again") from err
