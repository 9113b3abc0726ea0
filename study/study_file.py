"""The study file: one TOML file that says what a study is (`gesture-study study init` writes the
paper's, `paper.toml`, with comments).

Every key is known and typed: the tables every study has (`SCHEMA`), the tables its design reads
(`Design.tables`; the Likert design's [questionnaire] and its keys of [exclusions]) and its
platform's settings ([platform], `Platform.settings`). An unknown key, a wrong type, an unknown
method, renderer, design or platform, or a path that leaves the study's folder is one error naming
the key and its line. `[hit]`, the name of [platform] before platforms were a seam, is read as
MTurk's settings with a warning to rename it.
"""

from __future__ import annotations

import glob
import re
import tomllib
import warnings
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from core.errors import UserError, UserNotice
from study.briefing import TABLE as BRIEFING
from study.briefing import check_study as check_briefing
from study.definitions import ENGINES, EXCLUSION_DEFAULTS, FRAME_SIZE, PACES, RENDERERS, RETARGETS, frame_size, method_names

# the tables every study has: table -> key -> (type, default); a type (int, float, str, bool) or a list of one
SCHEMA = {
    "study": {"name": (str, "study"), "seed": (int, 0), "design": (str, "likert"), "sentences_per_participant": (int, 2)},
    "sentences": {"draw": (int, 0), "ids": ([str], []), "texts": ([str], []), "recordings": (str, ""),
                  "genea": (str, ""), "segments": ([str], []), "audio": (str, ""), "words": (str, ""),
                  "corpus": (str, ""), "source_fps": (float, 25.0), "word_times": (str, "frames")},
    "methods": {"names": ([str], ["ground_truth", "proposed", "nearest_neighbour", "random", "manual"]),
                "checkpoint": (str, ""), "reference": (str, "")},
    "stimuli": {"renderer": (str, "stick"), "retarget": (str, "ik"), "tts": (str, "piper"), "voice": (str, "en-us"),
                "pace": (str, "corpus"), "size": (str, "x".join(map(str, FRAME_SIZE)))},
    "exclusions": {key: (type(value), value) for key, value in EXCLUSION_DEFAULTS.items()},
    "briefing": BRIEFING,
}


# a [[systems]] entry: key -> (type, default); `joints` is a table of the toolkit's joints
SYSTEM_KEYS = {"name": (str, ""), "label": (str, ""), "colour": (str, ""), "motion": (str, ""), "function": (str, ""),
               "skeleton": (str, "auto"), "up": (str, "auto"), "nose_tip": (float, -1.0)}
SOURCES = ("draw", "ids", "texts", "recordings", "genea")  # [sentences]: exactly one says where they come from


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
    recordings: str  # a glob of recordings, one sentence each ("": none)
    genea: Path | None  # a GENEA data folder (wav/, tsv/, bvh/) and its segments
    segments: tuple[str, ...]
    audio: str  # each sentence's recording, a pattern with {sentence} ("": synthesised speech)
    words: str  # each recording's word timings, a pattern with {sentence} ("": found beside it, or aligned)
    corpus: Path | None
    source_fps: float
    word_times: str
    methods: tuple[str, ...]  # in the study's order: [methods] names, then the systems not named there
    systems: tuple  # the lab's own systems ([[systems]]: baselines.systems.System), by name among `methods`
    reference: str  # the method the others are compared with in the analysis
    checkpoint: Path | None
    renderer: str
    retarget: str  # with renderer "nao": "ik" or "direction" (`robot_sim.nao.retarget`)
    tts: str
    voice: str
    pace: str  # "corpus" (the corpus speakers' pace) or "engine" (the engine's own), `study.stimuli.make_stimulus`
    size: tuple[int, int]  # the videos' width and height in pixels
    tables: dict  # the design's own tables: table -> key -> value
    exclusions: dict  # [exclusions]: the shared rules' settings and the design's
    platform: str
    platform_settings: dict  # [platform] but its name
    briefing: dict  # [briefing]: the pages around the rated ones (`study.briefing`)

    @property
    def folder(self) -> Path:
        return self.path.parent

    @property
    def n_sentences(self) -> int:
        """How many sentences (for recordings: the files the pattern matches)."""
        import glob

        return (self.draw or len(self.sentence_ids) or len(self.texts) or len(self.segments)
                or len(glob.glob(self.recordings)))

    def where(self, table: str, key: str | None = None) -> str:
        """`file:line` of a key, for error messages."""
        return _Where(self.text, self.path)(table, key)

    def system(self, name: str):
        """The [[systems]] entry called `name`, or None."""
        return next((s for s in self.systems if s.name == name), None)

    def label(self, method: str) -> str:
        """How figures and reports name `method`: a system's label, else its class's."""
        from study.definitions import label_of

        system = self.system(method)
        return (system.label or system.name) if system else label_of(method)

    def colour(self, method: str) -> str | None:
        from study.definitions import colour_of

        system = self.system(method)
        return system.colour if system else colour_of(method)


def default_study_text(design: str = "likert") -> str:
    """The shipped study file of a design, with its comments (the Likert design's: the paper's)."""
    from study.designs import DESIGNS, get_design

    found = get_design(design, "--design")
    if not found.study_file:
        shipped = [n for n in DESIGNS.names() if get_design(n).study_file]
        raise UserError(f"--design {design}: ships no study file; start from one of {', '.join(shipped)} "
                        f"and set [study] design = \"{design}\"")
    package, name = found.study_file
    return resources.files(package).joinpath(name).read_text()


def load_study(path: str | Path) -> Study:
    """Read and check a study file."""
    path = Path(path)
    if path.is_dir():
        raise UserError(f"{path} is a folder; give a study file (`gesture-study study init --out study.toml` writes one)")
    try:
        text = path.read_text(encoding="utf-8-sig")  # a byte-order mark some editors write is not TOML
    except FileNotFoundError as err:
        raise UserError(f"{path}: no such study file; `gesture-study study init --out {path}` writes one") from err
    except (OSError, UnicodeDecodeError) as err:
        raise UserError(f"{path}: cannot read it ({err})") from err
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise UserError(f"{path}: not valid TOML ({err})") from err
    where = _Where(text, path)
    data = _renamed_hit(data, where)
    systems = _systems(data.pop("systems", []), path, where)
    design, platform, schema = _schema(data, where)
    values = _checked(data, schema, where)
    s, m, st = values["sentences"], values["methods"], values["stimuli"]
    given = [key for key in SOURCES if s[key]]
    if len(given) != 1:
        raise UserError(f"{path}: [sentences] needs exactly one of {', '.join(SOURCES)} (it has "
                        f"{', '.join(given) or 'none'})")
    if s["segments"] and not s["genea"]:
        raise UserError(f"{where('sentences', 'segments')}: segments are of a GENEA folder; set genea = \"...\" too")
    for key in ("audio", "words"):
        if s[key]:
            _placeholders(s[key], where("sentences", key), ("sentence",))
    if s["audio"] and (s["recordings"] or s["genea"]):
        raise UserError(f"{where('sentences', 'audio')}: recordings and GENEA's takes are the audio already; "
                        "drop audio")
    own = [system.name for system in systems]
    for name in m["names"]:
        if name not in method_names() and name not in own:
            raise UserError(f"{where('methods', 'names')}: unknown method {name!r}; choose from "
                            f"{', '.join(method_names())} (or give it as [[systems]])")
    if len(set(m["names"])) != len(m["names"]) or not (m["names"] or own):
        raise UserError(f"{where('methods', 'names')}: list each method once, at least one")
    methods = [*m["names"], *(name for name in own if name not in m["names"])]
    if m["reference"] and m["reference"] not in methods:
        raise UserError(f"{where('methods', 'reference')}: {m['reference']!r} is not one of the study's methods "
                        f"({', '.join(methods)})")
    # the paper's proposed model where the study has it, else the lab's own first system, else the first method
    reference = m["reference"] or ("proposed" if "proposed" in methods else own[0] if own else methods[0])
    if (s["texts"] or s["recordings"]) and "ground_truth" in methods:
        key = "texts" if s["texts"] else "recordings"
        raise UserError(f"{where('sentences', key)}: ground truth needs test sentences (ids or draw) or GENEA's "
                        f"takes, not {key}; drop it from [methods] names or name sentences by id")
    checks = [("stimuli", "renderer", RENDERERS), ("stimuli", "tts", ENGINES), ("stimuli", "retarget", RETARGETS),
              ("stimuli", "pace", PACES),
              ("sentences", "word_times", ("frames", "seconds"))]
    for table, key, allowed in checks:
        if values[table][key] not in allowed:
            raise UserError(f"{where(table, key)}: {key} = {values[table][key]!r}; choose one of {', '.join(allowed)}")
    try:
        size = frame_size(st["size"])
    except ValueError as err:
        raise UserError(f"{where('stimuli', 'size')}: {err}") from None
    recordings = len(glob.glob(str(path.parent.resolve() / s["recordings"]))) if s["recordings"] else 0
    n_sentences = s["draw"] or len(s["ids"]) or len(s["texts"]) or len(s["segments"]) or recordings or None
    per = values["study"]["sentences_per_participant"]
    if per < 1 or (n_sentences is not None and per > n_sentences):
        raise UserError(f"{where('study', 'sentences_per_participant')}: must be 1 to {n_sentences} "
                        "(the study's sentences)")
    if values["study"]["seed"] < 0:
        raise UserError(f"{where('study', 'seed')}: must be 0 or more")
    if s["draw"] < 0 or not s["source_fps"] > 0:
        raise UserError(f"{where('sentences', 'draw' if s['draw'] < 0 else 'source_fps')}: must be positive")
    platform_settings = {k: v for k, v in values["platform"].items() if k != "name"}
    platform.check_settings(platform_settings, where)
    study = Study(path=path, text=text, name=values["study"]["name"], seed=values["study"]["seed"],
                  design=design.name, sentences_per_participant=per, draw=s["draw"],
                  sentence_ids=tuple(s["ids"]), texts=tuple(s["texts"]),
                  recordings=_pattern(path, s["recordings"], where("sentences", "recordings")),
                  genea=_inside(path, s["genea"], where("sentences", "genea")), segments=tuple(s["segments"]),
                  audio=_pattern(path, s["audio"], where("sentences", "audio")),
                  words=_pattern(path, s["words"], where("sentences", "words")),
                  corpus=_inside(path, s["corpus"], where("sentences", "corpus")), source_fps=s["source_fps"],
                  word_times=s["word_times"], methods=tuple(methods), systems=tuple(systems), reference=reference,
                  checkpoint=_inside(path, m["checkpoint"], where("methods", "checkpoint")), renderer=st["renderer"],
                  retarget=st["retarget"], tts=st["tts"], voice=st["voice"], pace=st["pace"], size=size,
                  tables={t: values[t] for t in design.tables if t != "exclusions"}, briefing=dict(values["briefing"]),
                  exclusions=dict(values["exclusions"]), platform=platform.name, platform_settings=platform_settings)
    design.check_study(study, where)
    check_briefing(study, where)
    return study


def _systems(entries, path: Path, where) -> list:
    """The [[systems]] entries: each a name (a new one), a label and colour, and either motion files
    (a pattern inside the study's folder) or a function ("module:name")."""
    from baselines.systems import System
    from core.bvh import JOINT_MAPS, MAP_ALIASES
    from core.skeleton import JOINTS

    if not isinstance(entries, list) or not all(isinstance(e, dict) for e in entries):
        raise UserError(f"{where('systems')}: write each system as a [[systems]] table")
    systems, names = [], set()
    for number, entry in enumerate(entries, 1):
        at = f"{path}: [[systems]] number {number}"
        unknown = [k for k in entry if k not in SYSTEM_KEYS and k != "joints"]
        if unknown:
            raise UserError(f"{at}: unknown key {unknown[0]!r}; a system has {', '.join([*SYSTEM_KEYS, 'joints'])}")
        v = {key: _typed(entry.get(key, default), kind, f"{at} {key}") for key, (kind, default) in SYSTEM_KEYS.items()}
        name = v["name"]
        if not re.fullmatch(r"[A-Za-z0-9_-]{1,40}", name):
            raise UserError(f"{at}: name = {name!r}; give it a name of letters, digits, _ and - (it names files)")
        if name in names or name in method_names():
            raise UserError(f"{at}: name = {name!r} is taken (by another system or a method); choose another")
        names.add(name)
        if bool(v["motion"]) == bool(v["function"]):
            raise UserError(f"{at} ({name}): give either motion = \"files/{{sentence}}.bvh\" or "
                            "function = \"module:name\"")
        if v["motion"] and "{sentence}" not in v["motion"] and "{take}" not in v["motion"]:
            raise UserError(f"{at} ({name}): motion = {v['motion']!r} needs {{sentence}} (or {{take}}), the part that "
                            "differs between the files")
        if v["motion"]:
            _placeholders(v["motion"], f"{at} ({name}): motion", ("sentence", "take"))
        if v["up"].lstrip("+-") not in ("auto", "x", "y", "z") or v["up"] in ("+auto", "-auto"):
            raise UserError(f"{at} ({name}): up = {v['up']!r}; name the files' up axis: \"y\", \"z\" (or \"-y\", "
                            "...), or \"auto\"")
        if "nose_tip" in entry and not 0 <= v["nose_tip"] <= 2:
            raise UserError(f"{at} ({name}): nose_tip = {v['nose_tip']!r}; the nose's share of the way from the head "
                            "joint to its tip, 0 to 2 (1: at the tip)")
        if v["function"] and not re.fullmatch(r"[\w.]+:\w+", v["function"]):
            raise UserError(f"{at} ({name}): function = {v['function']!r}; write \"module:name\"")
        if v["colour"] and not re.fullmatch(r"#[0-9A-Fa-f]{6}", v["colour"]):
            raise UserError(f"{at} ({name}): colour = {v['colour']!r}; write it as \"#RRGGBB\"")
        if v["skeleton"] != "auto" and v["skeleton"] not in JOINT_MAPS and v["skeleton"] not in MAP_ALIASES:
            raise UserError(f"{at} ({name}): skeleton = {v['skeleton']!r}; choose one of "
                            f"{', '.join([*JOINT_MAPS, *MAP_ALIASES])} or \"auto\"")
        joints = entry.get("joints", {})
        if not isinstance(joints, dict) or any(k not in JOINTS for k in joints) or not all(
                isinstance(j, str) or (isinstance(j, list) and j and all(isinstance(x, str) for x in j))
                for j in joints.values()):
            raise UserError(f"{at} ({name}): joints must map the toolkit's joints ({', '.join(JOINTS)}) to the "
                            "file's joint names, e.g. joints = {right_elbow = \"RightForeArm\"}")
        systems.append(System(name, v["label"], v["colour"] or None,
                              _pattern(path, v["motion"], f"{at} motion") if v["motion"] else "", v["function"],
                              v["skeleton"], dict(joints), v["up"], v["nose_tip"] if "nose_tip" in entry else None,
                              path.parent.resolve()))
    return systems


def _placeholders(pattern: str, where: str, names: tuple[str, ...]) -> None:
    """A path pattern whose every {...} is one of `names`."""
    import string

    try:
        fields = [field for _, field, _, _ in string.Formatter().parse(pattern) if field is not None]
    except ValueError as err:
        raise UserError(f"{where}: {pattern!r} is not a pattern ({err}); write {{sentence}} where the names differ") \
            from None
    unknown = [f for f in fields if f not in names]
    if unknown:
        raise UserError(f"{where}: {{{unknown[0]}}} in {pattern!r}; a pattern has only "
                        f"{' or '.join('{' + n + '}' for n in names)}")


def _pattern(study_path: Path, pattern: str, where: str) -> str:
    """A path pattern (with {sentence}, {take} or a glob) resolved against the study's folder; its
    fixed part must stay inside it."""
    if not pattern:
        return ""
    fixed = re.split(r"[{*?\[]", pattern, maxsplit=1)[0]
    _inside(study_path, fixed or ".", where)
    return str(study_path.parent.resolve() / pattern)


def _renamed_hit(data: dict, where) -> dict:
    """[hit] (the name before platforms were a seam) read as MTurk's [platform], with a warning."""
    if "hit" not in data:
        return data
    if "platform" in data:
        raise UserError(f"{where('hit')}: [hit] is the old name of [platform], and the file has both; keep [platform]")
    if not isinstance(data["hit"], dict):
        raise UserError(f"{where('hit')}: hit must be a table ([hit])")
    warnings.warn(UserNotice(f"{where('hit')}: [hit] is now [platform] (with name = \"mturk\"); it was read as "
                             "MTurk's settings; rename it before your next study (the file's text keys its stimuli "
                             "and batches, so a renamed file builds them anew)"), stacklevel=3)
    return {**{k: v for k, v in data.items() if k != "hit"}, "platform": {"name": "mturk", **data["hit"]}}


def _schema(data: dict, where):
    """(the design, the platform, every table's keys) of the study file's [study] design and
    [platform] name."""
    from study.designs import get_design
    from study.platforms import get_platform

    names = {}
    for table, key, default in (("study", "design", "likert"), ("platform", "name", "mturk")):
        given = data.get(table, {})
        value = given.get(key, default) if isinstance(given, dict) else default
        names[table] = _typed(value, str, where(table, key))
    design = get_design(names["study"], where("study", "design"))
    platform = get_platform(names["platform"], where("platform", "name"))
    schema = {table: dict(keys) for table, keys in SCHEMA.items()}
    for table, keys in design.tables.items():
        schema.setdefault(table, {}).update(keys)
    schema["platform"] = {"name": (str, "mturk"), **platform.settings}
    return design, platform, schema


class _Where:  # also used where a key is checked against the corpus (study.stimulus_set)
    """`file:line` of a key in the study file's text, for error messages."""

    ALIASES = {"platform": "hit"}  # a table the file may hold under its old name

    def __init__(self, text: str, path: Path):
        self.lines, self.path = text.splitlines(), path

    def __call__(self, table: str, key: str | None = None) -> str:
        for name in (table, self.ALIASES.get(table)):
            current = None
            for number, line in enumerate(self.lines, 1):
                header = re.match(r"\s*\[\s*([\w.-]+)\s*\]", line)
                if header:
                    current = header.group(1)
                    if key is None and current == name:
                        return f"{self.path}:{number}"
                elif current == name and key is not None and re.match(rf"\s*{re.escape(key)}\s*=", line):
                    return f"{self.path}:{number}: [{name}] {key}"
        return f"{self.path}: [{table}]" + (f" {key}" if key else "")


def _checked(data: dict, schema: dict, where) -> dict:
    """Every table and key known and of its type, defaults filled in."""
    for table, content in data.items():
        if table not in schema:
            raise UserError(f"{where(table)}: unknown table [{table}]; the tables are {', '.join(schema)}")
        if not isinstance(content, dict):
            raise UserError(f"{where(table)}: {table} must be a table ([{table}])")
    out = {}
    for table, keys in schema.items():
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
