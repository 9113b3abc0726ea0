"""The layers' import rules (docs/design.md), checked on the source: the intended direction, not
whatever the code happens to do today."""

import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
OURS = {"cli", "core", "model", "baselines", "render", "robot_sim", "study", "analysis"}
ALLOWED = {
    "cli": OURS - {"cli"},
    "study": {"baselines", "render", "robot_sim", "model", "core"},
    "baselines": {"model", "core"},
    "robot_sim": {"model", "render", "core"},
    "render": {"core"},
    "analysis": set(),
    "model": {"core"},
    "core": set(),
}


def imported_packages(path: Path) -> set[str]:
    tree = ast.parse(path.read_text())
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(node.module.split(".")[0])
    return names & OURS


@pytest.mark.parametrize("package", sorted(OURS))
def test_package_imports_only_what_the_design_allows(package):
    files = list((ROOT / package).rglob("*.py"))
    assert files, f"{package} has no modules"
    assert (ROOT / package / "__init__.py").read_text().startswith('"""'), "each package says its job"
    for path in files:
        wrong = imported_packages(path) - ALLOWED[package] - {package}
        assert not wrong, f"{path.relative_to(ROOT)} imports {wrong}"


def test_light_modules_do_not_import_torch():
    code = (
        "import sys, core, core.types, core.paths, core.motion_io, model, model.corpus.ted, model.corpus.stats, model.synthetic.corpus, model.pca, model.wordvec, "
        "core.chunking, core.cache, model.seq2seq.vocabulary, model.figures.pca_poses, analysis, cli.main, study.plan, "
        "study.batch, study.ingest, study.exclusions, study.designs.likert, study.platforms.mturk, study.platforms.prolific, "
        "study.stimuli, render.stick, render.speech, render.video, baselines, baselines.bleu, baselines.evaluation; "
        "print('torch' in sys.modules, 'mujoco' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.split() == ["False", "False"]


def test_the_plan_the_scale_and_the_unflip_each_live_in_one_place():
    """`batch.json` is named by the batch folder's layout alone (study/batch_folder.py); the questionnaire's scale is
    defined once and the unflip written once (study/questionnaire.py)."""
    named, scales, unflips = [], [], []
    for package in sorted(OURS):
        for path in (ROOT / package).rglob("*.py"):
            tree = ast.parse(path.read_text())
            where = str(path.relative_to(ROOT))
            for node in ast.walk(tree):
                if isinstance(node, ast.Constant) and node.value == "batch.json":
                    named.append(where)
                if isinstance(node, ast.Assign) and any(isinstance(t, ast.Name) and t.id == "SCALE" for t in node.targets):
                    scales.append(where)
                if isinstance(node, ast.FunctionDef) and "unflip" in node.name:
                    unflips.append(where)
                if isinstance(node, ast.BinOp) and isinstance(node.op, ast.Sub) and \
                        isinstance(node.left, ast.Constant) and node.left.value == 6:  # "6 - answer", by hand
                    unflips.append(where)
    assert named == ["study/batch_folder.py"]
    assert scales == ["study/questionnaire.py"] and unflips == ["study/questionnaire.py"]


def module_imports() -> dict[str, set[str]]:
    """Each of the toolkit's modules -> the toolkit's modules it imports anywhere in its file (at
    the top or inside a function: a lazy import is still a dependency)."""
    modules = {}
    for package in OURS:
        for path in (ROOT / package).rglob("*.py"):
            parts = path.relative_to(ROOT).with_suffix("").parts
            modules[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path

    def known(name: str) -> str | None:  # a module, or the package of an imported name
        while name and name not in modules:
            name = name.rpartition(".")[0]
        return name or None

    graph = {}
    for name, path in modules.items():
        package = name if path.name == "__init__.py" else name.rpartition(".")[0]
        found = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                found |= {known(a.name) for a in node.names}
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    base = ".".join(package.split(".")[:len(package.split(".")) - node.level + 1] + ([base] if base else []))
                found |= {known(f"{base}.{a.name}") for a in node.names}
        graph[name] = found - {None, name}
    return graph


def import_loops(graph: dict[str, set[str]]) -> list[list[str]]:
    """The groups of modules that import each other, directly or around a loop (Tarjan's
    strongly connected components larger than one)."""
    index, low, stack, on_stack, loops = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            group = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                group.append(w)
                if w == v:
                    break
            if len(group) > 1:
                loops.append(sorted(group))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return loops


def test_no_two_modules_import_each_other():
    graph = module_imports()
    assert len(graph) > 150 and "study.server.app" in graph["study.server.run"]  # the graph is the real one
    assert import_loops({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]  # the finder finds
    assert import_loops(graph) == []
