"""`evaluate --also NAME=FOLDER`: a system given as motion files, one per test clip named after its
id, judged by the same measures as the built-in methods on the clips every folder covers."""

import json

import numpy as np

from model.corpus.ted import sentence_id
from cli.main import main
from core.motion_io import write_motion
from core.paths import file_part
from core.types import Motion
from model.corpus.ted import load_corpus


def test_systems_given_as_folders_are_rows_of_the_evaluation(small_corpus, tmp_path, capsys):
    clips = load_corpus(small_corpus).split("test")
    assert len(clips) >= 2
    copy, still, fewer = tmp_path / "copy", tmp_path / "still", tmp_path / "fewer"
    for clip in clips:
        name = file_part(sentence_id(clip))
        write_motion(clip.motion, copy / f"{name}.npz")  # people's own motion: ground truth's figures
        rest = np.repeat(clip.motion.poses[:1], len(clip.motion) + 6, axis=0)  # longer than the clip: trimmed
        write_motion(Motion(rest, clip.motion.fps), still / f"{name}.bvh")
    for clip in clips[:-1]:
        write_motion(clip.motion, fewer / f"{file_part(sentence_id(clip))}.json")
    (tmp_path / "unrelated").mkdir()
    (tmp_path / "unrelated" / "talk.npz").write_bytes(b"")

    assert main(["evaluate", "--corpus", str(small_corpus), "--bootstrap", "0", "--json",
                 "--also", f"copy={copy}", f"still={still}"]) == 0
    result = json.loads(capsys.readouterr().out)
    rows = result["rows"]
    assert result["settings"]["clips"] == len(clips)
    assert result["settings"]["clips_covered_by_folders"] == sorted(sentence_id(c) for c in clips)
    assert rows["copy"]["mae"] < 1e-5 and abs(rows["copy"]["fgd"]) < 1e-4  # what ground truth itself scores
    assert rows["still"]["mae"] > 0.01 and rows["still"]["fgd"] > rows["copy"]["fgd"]
    assert rows["still"]["acceleration_ratio"] < 0.05  # a motionless pose: no acceleration
    assert set(rows) >= {"ground_truth", "proposed", "nearest_neighbour", "random", "manual"}

    # folders covering fewer clips: every row on the clips they all cover
    assert main(["evaluate", "--corpus", str(small_corpus), "--bootstrap", "0", "--json",
                 "--also", f"copy={copy}", f"fewer={fewer}"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["settings"]["clips"] == len(clips) - 1 and result["rows"]["fewer"]["mae"] < 1e-5

    assert main(["evaluate", "--corpus", str(small_corpus), "--also", f"x={tmp_path / 'unrelated'}"]) == 2
    error = capsys.readouterr().err.strip().splitlines()[-1]  # after the corpus's progress bars
    assert error.startswith("gesture-study: error: --also x=") and "no motion file named after a clip" in error
    assert f"{file_part(sentence_id(clips[0]))}.bvh" in error
    assert main(["evaluate", "--corpus", str(small_corpus), "--also", f"x={tmp_path / 'none'}"]) == 2
    assert "no checkpoint file or folder of motion files" in capsys.readouterr().err
