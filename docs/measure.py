"""The numbers of the README and docs/ that a command measures, made by this script, so that none
goes stale silently.

Each measurement writes one fragment, `docs/measured/NAME.md` (a table, or a benchmark's printed
figures), whose first line says what made it. Tables of training runs that take an hour each (the
experiments of docs/model.md) are records of those runs, each with its command, not remade here. A page shows a fragment between two markers:

    <!-- measured: NAME -->
    ...the fragment, as this script wrote it...
    <!-- /measured -->

`tests/test_docs.py` checks that every marked block is its fragment as written, and remeasures the
deterministic ones (the objective evaluation, Table I), failing when the code's figures have moved
away from the pages'. Timings (the benchmarks' fragments) cannot be compared on a shared machine:
only their inclusion is checked.

    ./dev run python docs/measure.py                 # remeasure the deterministic fragments, include all
    ./dev run python docs/measure.py --bench         # run every benchmark under bench/, include all
    ./dev run python docs/measure.py --include       # only copy the fragments into the pages
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MEASURED = ROOT / "docs" / "measured"
BLOCK = re.compile(r"(<!-- measured: ([\w-]+) -->\n)(.*?)(<!-- /measured -->)", re.S)
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
NAMES = {"ground_truth": "ground truth", "proposed": "proposed", "nearest_neighbour": "nearest neighbour",
         "random": "random training motion", "manual": "manual"}


def evaluation_table() -> str:
    """The shipped checkpoint and every method on the default corpus's test split (`gesture-study
    evaluate`, seed 0): the figures with their 95% intervals over clip resamples, the real-vs-real
    row, GENEA's numerical measures, each method's paired difference from the proposed one, and the
    arms' joints' acceleration ratios."""
    from baselines.evaluation import evaluate_methods
    from core.skeleton import JOINTS

    result = evaluate_methods(None, seed=0, progress=False)
    names = {**NAMES, "real_vs_real": "real vs real (halves)"}

    def cell(name, key, digits):
        value, interval = result.rows[name].get(key), result.intervals.get(name, {}).get(key)
        if value is None:
            return "-"
        text = "0" if value == 0 else f"{value:.{digits}f}"
        return f"{text} [{interval[0]:.{digits}f}, {interval[1]:.{digits}f}]" if interval and value != 0 else text

    def table(columns, rows):
        lines = ["| method | " + " | ".join(h for _, h, _ in columns) + " |", "|" + " --- |" * (len(columns) + 1)]
        return lines + [f"| {names.get(n, n)} | " + " | ".join(cell(n, k, d) for k, _, d in columns) + " |" for n in rows]

    main = [("mae", "MAE", 3), ("acceleration_ratio", "accel/GT", 2), ("jerk_ratio", "jerk/GT", 2),
            ("diversity", "diversity", 2), ("fgd", "FGD", 2), ("semantic", "semantic", 3)]
    genea = [("step_fd", "step FD", 2), ("pose_fd", "pose FD", 3), ("speed_hellinger", "speed H", 3),
             ("acceleration_hellinger", "accel H", 3), ("cca", "CCA", 3)]
    out = table(main, result.rows) + ["", "GENEA's numerical measures:", ""] + table(genea, result.rows)
    columns = [("fgd", "FGD", 2), ("semantic", "semantic", 3), ("step_fd", "step FD", 2), ("cca", "CCA", 3)]
    out += ["", "Each method minus the proposed one, paired over the same clip resamples:", "",
            "| method | " + " | ".join(h for _, h, _ in columns) + " |", "|" + " --- |" * (len(columns) + 1)]
    for name, differences in result.differences.items():
        out.append(f"| {names.get(name, name)} | " + " | ".join(
            "{:+.{d}f} [{:+.{d}f}, {:+.{d}f}]".format(*differences[k], d=d) for k, _, d in columns) + " |")
    arms = [i for i, j in enumerate(JOINTS) if j.split("_")[-1] in ("shoulder", "elbow", "wrist")]
    out += ["", "Each arm joint's mean acceleration / ground truth's:", "",
            "| method | " + " | ".join(JOINTS[i].replace("_", " ") for i in arms) + " |", "|" + " --- |" * (len(arms) + 1)]
    for name, row in result.rows.items():
        if name not in ("ground_truth", "real_vs_real"):
            low, high = result.intervals[name]["joint_acceleration_ratio"]
            out.append(f"| {names.get(name, name)} | " + " | ".join(
                f"{row['joint_acceleration_ratio'][i]:.2f} [{low[i]:.2f}, {high[i]:.2f}]" for i in arms) + " |")
    s = result.settings
    return _fragment("`./dev run python docs/measure.py evaluation` (`gesture-study evaluate`: the shipped checkpoint, "
                     f"the default corpus's test split, {s['clips']} clips, seed 0, feature model {s['feature_model']}, "
                     f"{s['bootstrap']} clip resamples)", "\n".join(out))


def table_1() -> str:
    """The paper's Table I for the default synthetic corpus (`gesture-study corpus stats`)."""
    from model.corpus.stats import corpus_stats
    from model.corpus.ted import load_corpus
    from model.synthetic.corpus import default_corpus

    return _fragment("`./dev run python docs/measure.py table_1` (`gesture-study corpus stats` of the default corpus)",
                     "```\n" + corpus_stats(load_corpus(default_corpus(progress=False), progress=False)).table() + "\n```")


def fine_tune_curve() -> str:
    """The shipped checkpoint's own training record: each epoch of the run that made it (its second
    stage, which started from the first stage's epoch 29), as its history holds it."""
    from model.seq2seq.checkpoint import load_file
    from model.seq2seq.generate import DEFAULT_CHECKPOINT

    checkpoint = load_file(DEFAULT_CHECKPOINT)
    history, kept = checkpoint["history"], checkpoint["epoch"]
    shown = [h for h in history if h["epoch"] in {1, 2, 4, 6, 8, 10, 12, 13, 14, 15, kept}]

    def cells(key, digits):
        return " | ".join((f"**{h[key]:.{digits}f}**" if h["epoch"] == kept else f"{h[key]:.{digits}f}") for h in shown)

    rows = ["| fine-tune epoch | " + " | ".join(f"**{h['epoch']}**" if h["epoch"] == kept else str(h["epoch"])
                                                for h in shown) + " |",
            "|" + " --- |" * (len(shown) + 1),
            f"| val MSE | {cells('val_mse', 3)} |", f"| clips: FGD | {cells('val_clip_fgd', 2)} |",
            f"| clips: accel/GT | {cells('val_clip_acceleration_ratio', 2)} |",
            f"| clips: semantic | {cells('val_clip_semantic', 2)} |"]
    return _fragment("`./dev run python docs/measure.py fine_tune_curve` (the shipped checkpoint's history; epoch "
                     f"{kept}, in bold, is the one it keeps)", "\n".join(rows))


def lifting_table() -> str:
    """The shipped lifting network's depth error on the synthetic corpus's held-out 3D truth
    (`gesture-study robot lift-eval`)."""
    import json
    import subprocess

    out = subprocess.run([sys.executable, "-m", "cli.main", "robot", "lift-eval", "--held-out-speakers", "3", "--json"],
                         capture_output=True, text=True, check=True, cwd=ROOT).stdout
    data = json.loads(out)
    unseen = data["held_out_speakers"]
    rows = [f"| | elbows and wrists | 90th percentile | with {data['noise_2d']} of 2D noise | every joint |",
            "| --- | --- | --- | --- | --- |"]
    for label, table in (("", data["depth_error"]), (" (speakers unseen)", unseen["depth_error"])):
        rows += [f"| {name}{label} | {row['arm']:.4f} | {row['arm_p90']:.4f} | {row['arm_noisy']:.4f} | "
                 f"{row['every']:.4f} |" for name, row in table.items()]
    return _fragment(f"`./dev run python docs/measure.py lifting` (`gesture-study robot lift-eval --held-out-speakers 3`: "
                     f"{data['held_out_poses']:,} held-out poses of speakers seen in training; "
                     f"{unseen['poses']:,} of speakers {', '.join(unseen['speakers'])}, with a network trained "
                     "afresh without them; shoulder widths)", "\n".join(rows))


def robot_frame() -> str:
    """A frame of a robot stimulus, as a participant sees it: the proposed method's video of
    FRAME_TEXT (the study's voice and pace), the frame on FRAME_WORD, written beside the page as
    docs/robot_stimulus_frame.png."""
    import tempfile

    import imageio_ffmpeg
    import numpy as np
    from PIL import Image

    from study.stimuli import make_stimulus, write_stimulus_video

    stimulus = make_stimulus(FRAME_TEXT, "proposed", tts="piper", pace="corpus")
    word = next(w for w in stimulus.speech.transcript.words if w.text == FRAME_WORD)
    with tempfile.TemporaryDirectory() as folder:
        video = write_stimulus_video(stimulus, Path(folder) / "nao.mp4", "nao")
        reader = imageio_ffmpeg.read_frames(str(video.path))
        width, height = next(reader)["size"]
        wanted = round((word.start + word.end) / 2 * 30)
        frame = next(f for i, f in enumerate(reader) if i == wanted)
    image = ROOT / "docs" / "robot_stimulus_frame.png"
    Image.fromarray(np.frombuffer(frame, np.uint8).reshape(height, width, 3)).save(image, optimize=True)
    return _fragment(f"`./dev run python docs/measure.py robot_frame` (the proposed method's NAO stimulus of "
                     f"\"{FRAME_TEXT}\", frame {wanted} of the video, on \"{FRAME_WORD}\")",
                     f"![a frame of a robot stimulus: the simulated NAO on \"{FRAME_WORD}\" of \"{FRAME_TEXT}\"]"
                     f"({image.name})")


# the planning cases of issue 28: two methods 10 slider points apart, and MAS 0.3 apart, among four
POWER_CASES = (("parallel", {"ground_truth": 70.0, "proposed": 55.0, "nearest_neighbour": 50.0, "random": 45.0},
                "10 slider points"),
               ("appropriateness", {"ground_truth": 0.8, "proposed": 0.48, "nearest_neighbour": 0.3, "random": 0.15},
                "MAS 0.3"))


def design_power_table() -> str:
    """Participants needed for 80% power to separate proposed from random in the parallel-slider
    and the matched/mismatched designs (`analysis.participants_needed`, 200 simulated studies per
    count, 8 pages per participant, the model's default spreads)."""
    from analysis import DesignSimulation, participants_needed

    rows = ["| design | difference (proposed - random) | participants | power (95% interval) |",
            "| --- | --- | --- | --- |"]
    for design, effects, label in POWER_CASES:
        table = participants_needed(DesignSimulation(design, effects=effects, pages=8), ("proposed", "random"),
                                    n_simulations=200, progress=False)
        for row in table.itertuples():
            mark = " **(80% reached)**" if row.reached else ""
            rows.append(f"| {design} | {row.difference:.2f} ({label}) | {row.participants} | "
                        f"{row.power:.3f} ({row.ci_low:.2f}-{row.ci_high:.2f}){mark} |")
    return _fragment("`./dev run python docs/measure.py design_power` (`analysis.participants_needed`: 200 simulated "
                     "studies per participant count, 8 pages each, four methods, Holm over their six pairs; "
                     "the models' spreads are `analysis.DesignSimulation`'s defaults)", "\n".join(rows))


def design_rankings() -> str:
    """One simulated study of each side-by-side design, the same four methods in the same true
    order (the designs' default effects, `DesignSimulation`, 20 participants, 8 pages each, seed 0): each
    design's ranking, and how it agrees with the parallel design's (Kendall's tau)."""
    from analysis import (DesignSimulation, appropriateness_summary, bradley_terry, ranking_agreement, rating_summary,
                          simulate_design)

    scores = {
        "parallel": rating_summary(simulate_design(DesignSimulation("parallel", participants=20))).set_index(
            "method")["mean"],
        "appropriateness": appropriateness_summary(simulate_design(DesignSimulation(
            "appropriateness", participants=20))).set_index("method")["mas"],
        "pairwise": bradley_terry(simulate_design(DesignSimulation("pairwise", participants=20))).set_index(
            "method")["log_strength"]}
    rows = ["| design | measure | ranking | Kendall's tau with the parallel design's (p) |", "| --- | --- | --- | --- |"]
    measures = {"parallel": "mean rating", "appropriateness": "MAS", "pairwise": "Bradley-Terry log-strength"}
    for design, score in scores.items():
        agreement = ranking_agreement(scores["parallel"], score).iloc[0]
        ranking = " > ".join(score.sort_values(ascending=False).index)
        rows.append(f"| {design} | {measures[design]} | {ranking} | {agreement['tau']:.2f} ({agreement['p']:.3f}) |")
    return _fragment("`./dev run python docs/measure.py design_rankings` (one simulated study per design: 20 "
                     "participants, 8 pages each, the true order ground_truth > proposed > nearest_neighbour > random, "
                     "seed 0; `analysis.ranking_agreement`)", "\n".join(rows))


def careless_rules() -> str:
    """The paper's design's exclusion rules against careful participants and six kinds of careless
    ones (`bench/bench_careless.py`, 200 of each, seed 0)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("bench_careless", ROOT / "bench" / "bench_careless.py")
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    return _fragment("`./dev run python docs/measure.py careless_rules` (`bench/bench_careless.py`: 200 simulated "
                     "participants of each kind, seed 0, the study file's default thresholds)",
                     bench.markdown(bench.careless_table(200, 0), 200))


VALIDITY = ROOT / "analysis" / "validity.json"  # the rates the report cites, beside the analysis


def validity() -> str:
    """Every printed test's false positives under no effect (and departures) and power
    (`bench/bench_validity.py`: 400 simulated studies per case of the paper's design, 200 of them
    with the mixed ordinal model, 1000 of each side-by-side design, seed 0); also writes the rates
    the report cites (analysis/validity.json)."""
    import json

    sys.path.insert(0, str(ROOT / "bench"))  # imported by name: its workers find the jobs' functions there
    import bench_validity as bench

    table = bench.validity_table(400, 200, 1000, 0, progress=False)
    cited = {f"{row.design}|{row.case}|{row.test}": {"rate": round(row.rate, 4), "n": int(row.n)}
             for row in table.itertuples() if "power" not in row.case
             and (not row.printed or not bench.holds(row._asdict()))}
    VALIDITY.write_text(json.dumps({"made_by": "./dev run python docs/measure.py validity", "participants": 20,
                                    "rates": cited}, indent=1, sort_keys=True) + "\n")
    return _fragment("`./dev run python docs/measure.py validity` (`bench/bench_validity.py`: 400 simulated studies "
                     "per case of the paper's design, 200 of them with the mixed ordinal model, 1000 per case of each "
                     "side-by-side design, 20 participants, seed 0; a 99% interval above 5% is marked)",
                     bench.markdown(table))


FRAME_TEXT, FRAME_WORD = "we can hold the whole world in our hands", "whole"
MEASUREMENTS = {"evaluation": evaluation_table, "table_1": table_1, "fine_tune_curve": fine_tune_curve,
                "lifting": lifting_table, "robot_frame": robot_frame, "design_power": design_power_table,
                "design_rankings": design_rankings, "careless_rules": careless_rules, "validity": validity}
# the benchmarks: fragment name -> (script, its arguments); their figures are timings, never compared
BENCHMARKS = {"bench_demo_full": ("bench_demo.py", ["--full"]), "bench_demo_quick": ("bench_demo.py", []),
              "bench_corpus": ("bench_corpus.py", ["--hours", "8"]), "bench_bleu": ("bench_bleu.py", []),
              "bench_video": ("bench_video.py", []),
              "bench_inference": ("bench_inference.py", []), "bench_training": ("bench_training.py", []),
              "bench_stimuli": ("bench_stimuli.py", []), "bench_analysis": ("bench_analysis.py", []),
              "bench_robot": ("bench_robot.py", []), "bench_ingest": ("bench_ingest.py", []),
              "bench_retarget": ("bench_retarget.py", []), "bench_server": ("bench_server.py", []),
              "bench_ordinal_mixed": ("bench_ordinal_mixed.py", []), "bench_cluster": ("bench_cluster.py", []),
              "bench_alignment": ("bench_alignment.py", []), "bench_delivery": ("bench_delivery.py", []),
              "check_genea": ("check_genea.py", [])}  # needs $GENEA_EVALUATIONS: a checkout of genea_numerical_evaluations


def run_benchmark(name: str) -> str:
    """Run one benchmark script and return its printed figures as a fragment."""
    import subprocess

    script, arguments = BENCHMARKS[name]
    printed = subprocess.run([sys.executable, str(ROOT / "bench" / script), *arguments], capture_output=True,
                             text=True, check=True, cwd=ROOT).stdout
    command = " ".join([f"bench/{script}", *arguments])
    return _fragment(f"`./dev run python docs/measure.py --bench {name}` (`{command}`, on one of these 2-core machines)",
                     "```\n" + printed.rstrip() + "\n```")


def _fragment(made_by: str, body: str) -> str:
    return f"*Made by {made_by}; not edited by hand.*\n\n{body.rstrip()}\n"


def write_fragment(name: str, text: str) -> Path:
    """Write `docs/measured/NAME.md` (a benchmark script's figures go through here too)."""
    MEASURED.mkdir(exist_ok=True)
    path = MEASURED / f"{name}.md"
    path.write_text(text)
    return path


def blocks(page: Path) -> list[tuple[str, str]]:
    """(fragment name, what the page shows between its markers) of every marked block of a page."""
    return [(m.group(2), m.group(3)) for m in BLOCK.finditer(page.read_text())]


def include() -> list[Path]:
    """Copy every fragment into the pages' marked blocks; returns the pages changed."""
    changed = []
    for page in PAGES:
        text = page.read_text()
        new = BLOCK.sub(lambda m: m.group(1) + (MEASURED / f"{m.group(2)}.md").read_text() + m.group(4), text)
        if new != text:
            page.write_text(new)
            changed.append(page)
    return changed


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("names", nargs="*", help=f"measurements to make (default all: {', '.join(MEASUREMENTS)})")
    parser.add_argument("--include", action="store_true", help="only copy the fragments into the pages")
    parser.add_argument("--bench", nargs="*", metavar="NAME", default=None,
                        help=f"run benchmarks instead (default all: {', '.join(BENCHMARKS)})")
    args = parser.parse_args(argv)
    if args.bench is not None:
        for name in args.bench or BENCHMARKS:
            if name not in BENCHMARKS:
                parser.error(f"no benchmark {name!r}; choose from {', '.join(BENCHMARKS)}")
            print(f"wrote {write_fragment(name, run_benchmark(name))}", flush=True)
    elif not args.include:
        for name in args.names or MEASUREMENTS:
            if name not in MEASUREMENTS:
                parser.error(f"no measurement {name!r}; choose from {', '.join(MEASUREMENTS)}")
            print(f"wrote {write_fragment(name, MEASUREMENTS[name]())}")
    for page in include():
        print(f"included the fragments in {page.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
