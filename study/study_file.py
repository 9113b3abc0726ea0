"""The study file: one TOML file that says what a study is (`gesture-study study init` writes the
paper's, `paper.toml`, with comments).

Every key is known and typed below (`SCHEMA`); an unknown key, a wrong type, an unknown method or
renderer, or a path that leaves the study's folder is one error naming the key and its line.
"""

from __future__ import annotations

import re
import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from core.errors import UserError

RENDERERS = ("stick", "nao")  # the stick figure (the paper's stimuli), the simulated NAO (its Section VI)
DESIGNS = ("likert",)  # one video per page rated on Table II; further designs join as new values
ENGINES = ("espeak", "gtts", "piper")
# table -> key -> (type, default); a type (int, float, str, bool) or a list of one
SCHEMA = {
    "study": {"name": (str, "study"), "seed": (int, 0), "design": (str, "likert"), "sentences_per_participant": (int, 2)},
    "sentences": {"draw": (int, 0), "ids": ([str], []), "texts": ([str], []), "corpus": (str, ""),
                  "source_fps": (float, 25.0), "word_times": (str, "frames")},
    "methods": {"names": ([str], ["ground_truth", "proposed", "nearest_neighbour", "random", "manual"]),
                "checkpoint": (str, "")},
    "stimuli": {"renderer": (str, "stick"), "tts": (str, "espeak"), "voice": (str, "en-us")},
    "questionnaire": {"attention_checks": (bool, True), "impressions": (bool, True)},
    "exclusions": {"instructed_response": (bool, True), "word_questions": (bool, True),
                   "opposed_spread": (int, 4), "opposed_share": (float, 0.2), "min_impression_words": (int, 3),
                   "repeated_impressions": (float, 0.5), "one_hit_per_worker": (bool, True),
                   "min_watch_share": (float, 0.9)},
    "hit": {"title": (str, "Rate the gestures of an animated speaker"),
            "description": (str, "Watch short videos and answer questions about each."), "keywords": (str, "gesture"),
            "reward": (str, "1.00"), "assignment_duration_s": (int, 3600), "lifetime_s": (int, 604800),
            "auto_approval_delay_s": (int, 259200)},
}


@dataclass(frozen=True)
class Study:
    """A checked study file; paths resolved against its folder."""

    path: Path
    text: str  # the file as read (its hash goes into every manifest and batch)
    name: str
    seed: int
    design: str
    sentences_per_participant: int
    draw: int
    sentence_ids: tuple[str, ...]
    texts: tuple[str, ...]
    corpus: Path | None
    source_fps: float
    word_times: str
    methods: tuple[str, ...]
    checkpoint: Path | None
    renderer: str
    tts: str
    voice: str
    attention_checks: bool
    impressions: bool
    hit: dict
    exclusions: dict

    @property
    def folder(self) -> Path:
        return self.path.parent

    @property
    def n_sentences(self) -> int:
        return self.draw or len(self.sentence_ids) or len(self.texts)


def default_study_text() -> str:
    """The shipped study file of the paper, with its comments."""
    return resources.files("study").joinpath("paper.toml").read_text()


def load_study(path: str | Path) -> Study:
    """Read and check a study file."""
    path = Path(path)
    if path.is_dir():
        raise UserError(f"{path} is a folder; give a study file (`gesture-study study init --out study.toml` writes one)")
    try:
        text = path.read_text()
    except FileNotFoundError as err:
        raise UserError(f"{path}: no such study file; `gesture-study study init --out {path}` writes one") from err
    except (OSError, UnicodeDecodeError) as err:
        raise UserError(f"{path}: cannot read it ({err})") from err
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise UserError(f"{path}: not valid TOML ({err})") from err
    values = _checked(data, text, path)
    where = _Where(text, path)
    s, m, st = values["sentences"], values["methods"], values["stimuli"]
    given = [key for key in ("draw", "ids", "texts") if s[key]]
    if len(given) != 1:
        raise UserError(f"{path}: [sentences] needs exactly one of draw, ids and texts (it has "
                        f"{', '.join(given) or 'none'})")
    from baselines.registry import METHODS

    for name in m["names"]:
        if name not in METHODS:
            raise UserError(f"{where('methods', 'names')}: unknown method {name!r}; choose from {', '.join(METHODS)}")
    if len(set(m["names"])) != len(m["names"]) or not m["names"]:
        raise UserError(f"{where('methods', 'names')}: list each method once, at least one")
    if s["texts"] and "ground_truth" in m["names"]:
        raise UserError(f"{where('sentences', 'texts')}: ground truth needs test sentences (ids or draw), "
                        "not texts; drop it from [methods] names or name sentences by id")
    checks = [("study", "design", DESIGNS), ("stimuli", "renderer", RENDERERS), ("stimuli", "tts", ENGINES),
              ("sentences", "word_times", ("frames", "seconds"))]
    for table, key, allowed in checks:
        if values[table][key] not in allowed:
            raise UserError(f"{where(table, key)}: {key} = {values[table][key]!r}; choose one of {', '.join(allowed)}")
    n_sentences = s["draw"] or len(s["ids"]) or len(s["texts"])
    per = values["study"]["sentences_per_participant"]
    if not 1 <= per <= n_sentences:
        raise UserError(f"{where('study', 'sentences_per_participant')}: must be 1 to {n_sentences} (the study's sentences)")
    if values["study"]["seed"] < 0:
        raise UserError(f"{where('study', 'seed')}: must be 0 or more")
    if s["draw"] < 0 or not s["source_fps"] > 0:
        raise UserError(f"{where('sentences', 'draw' if s['draw'] < 0 else 'source_fps')}: must be positive")
    if not re.fullmatch(r"\d+(\.\d\d)?", values["hit"]["reward"]):
        raise UserError(f"{where('hit', 'reward')}: reward = {values['hit']['reward']!r}; US dollars as text, e.g. \"1.50\"")
    return Study(path=path, text=text, name=values["study"]["name"], seed=values["study"]["seed"],
                 design=values["study"]["design"], sentences_per_participant=per, draw=s["draw"],
                 sentence_ids=tuple(s["ids"]), texts=tuple(s["texts"]),
                 corpus=_inside(path, s["corpus"], where("sentences", "corpus")), source_fps=s["source_fps"],
                 word_times=s["word_times"], methods=tuple(m["names"]),
                 checkpoint=_inside(path, m["checkpoint"], where("methods", "checkpoint")), renderer=st["renderer"],
                 tts=st["tts"], voice=st["voice"], **values["questionnaire"], hit=dict(values["hit"]),
                 exclusions=dict(values["exclusions"]))


class _Where:  # also used where a key is checked against the corpus (study.stimulus_set)
    """`file:line` of a key in the study file's text, for error messages."""

    def __init__(self, text: str, path: Path):
        self.lines, self.path = text.splitlines(), path

    def __call__(self, table: str, key: str | None = None) -> str:
        current = None
        for number, line in enumerate(self.lines, 1):
            header = re.match(r"\s*\[\s*([\w.-]+)\s*\]", line)
            if header:
                current = header.group(1)
                if key is None and current == table:
                    return f"{self.path}:{number}"
            elif current == table and key is not None and re.match(rf"\s*{re.escape(key)}\s*=", line):
                return f"{self.path}:{number}: [{table}] {key}"
        return f"{self.path}: [{table}]" + (f" {key}" if key else "")


def _checked(data: dict, text: str, path: Path) -> dict:
    """Every table and key known and of its type, defaults filled in."""
    where = _Where(text, path)
    for table, content in data.items():
        if table not in SCHEMA:
            raise UserError(f"{where(table)}: unknown table [{table}]; the tables are {', '.join(SCHEMA)}")
        if not isinstance(content, dict):
            raise UserError(f"{where(table)}: {table} must be a table ([{table}])")
    out = {}
    for table, keys in SCHEMA.items():
        given = data.get(table, {})
        for key in given:
            if key not in keys:
                raise UserError(f"{where(table, key)}: unknown key; [{table}] has {', '.join(keys)}")
        out[table] = {}
        for key, (kind, default) in keys.items():
            value = given.get(key, default)
            out[table][key] = _typed(value, kind, where(table, key))
    return out


def _typed(value, kind, where: str):
    if isinstance(kind, list):
        if not isinstance(value, list) or not all(isinstance(v, kind[0]) and not isinstance(v, bool) for v in value):
            raise UserError(f"{where}: must be a list of {kind[0].__name__}s, e.g. [\"a\", \"b\"]")
        return list(value)
    if kind is float and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    if not isinstance(value, kind) or (kind is not bool and isinstance(value, bool)):
        example = {int: "5", float: "25.0", str: '"text"', bool: "true"}[kind]
        raise UserError(f"{where}: must be {'a ' + kind.__name__ if kind is not int else 'an int'}, e.g. {example}; "
                        f"got {value!r}")
    return value


def _inside(study_path: Path, relative: str, where: str) -> Path | None:
    """A path of the study file, resolved against its folder; refused when it leaves the folder."""
    if not relative:
        return None
    folder = study_path.parent.resolve()
    resolved = (folder / relative).resolve()
    if resolved != folder and folder not in resolved.parents:
        raise UserError(f"{where}: {relative!r} leaves the study's folder {folder}; keep what the study uses beside it")
    return resolved
