"""The study file: the shipped paper's study, and one line naming the key and line for each mistake."""

import pytest

from core import UserError
from cli.main import main
from study.study_file import default_study_text, load_study


def write(tmp_path, text, name="study.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_the_shipped_study_is_the_papers(tmp_path, capsys):
    from study.briefing import DEFAULT_CONSENT, DEFAULT_DEBRIEF

    path = tmp_path / "study.toml"
    assert main(["study", "init", "--out", str(path)]) == 0
    assert path.read_text() == default_study_text() and "# " in path.read_text()
    study = load_study(path)
    assert (study.draw, study.sentences_per_participant, study.seed) == (5, 2, 2019)
    assert study.methods == ("ground_truth", "proposed", "nearest_neighbour", "random", "manual")
    assert (study.renderer, study.tts, study.design) == ("stick", "piper", "likert")
    assert (study.pace, study.retarget) == ("corpus", "ik")  # the corpus speakers' pace; NAO within its limits
    assert study.size == (640, 480)
    assert study.corpus is None and study.checkpoint is None and study.platform_settings["reward"] == "3.00"
    assert (study.platform, study.tables) == ("mturk", {"questionnaire": {"attention_checks": True, "impressions": True}})
    assert study.briefing == {"welcome": "", "consent": DEFAULT_CONSENT, "audio_check": True,
                                        "practice": False, "debrief": DEFAULT_DEBRIEF}
    assert main(["study", "init", "--out", str(path)]) == 2 and "exists" in capsys.readouterr().err
    assert main(["study", "check", str(path)]) == 0
    printed = capsys.readouterr().out
    assert "5 drawn from the test split, 2 per participant" in printed and "design likert, platform mturk" in printed
    assert "designs: likert (one video per page" in printed and "platforms: mturk (Amazon Mechanical Turk" in printed


MISTAKES = [
    ("[study]\nseed = 1\ncolour = 'red'\n", "study.toml:3: [study] colour: unknown key; [study] has name, seed"),
    ("[stimulus]\nrenderer = 'stick'\n", "study.toml:1: unknown table [stimulus]"),
    ("[study]\nseed = 'one'\n", "study.toml:2: [study] seed: must be an int, e.g. 5; got 'one'"),
    ("[study]\nseed = true\n", "[study] seed: must be an int"),
    ("[methods]\nnames = ['proposed', 'magic']\n", "study.toml:2: [methods] names: unknown method 'magic'"),
    ("[methods]\nnames = ['proposed', 3]\n", "[methods] names: must be a list of strs"),
    ("[stimuli]\nrenderer = 'robot'\n", "study.toml:2: [stimuli] renderer: renderer = 'robot'; choose one of stick, nao"),
    ("[stimuli]\npace = 'slow'\n", "study.toml:2: [stimuli] pace: pace = 'slow'; choose one of corpus, engine"),
    ("[stimuli]\nretarget = 'copy'\n", "study.toml:2: [stimuli] retarget: retarget = 'copy'; choose one of ik, direction"),
    ("[stimuli]\nsize = 'hd'\n", "study.toml:2: [stimuli] size: write the size as WIDTHxHEIGHT, such as 1280x720, not 'hd'"),
    ("[stimuli]\nsize = '1281x720'\n", "study.toml:2: [stimuli] size: '1281x720': width and height must be even, 160 to 3840"),
    ("[stimuli]\nsize = '8000x6000'\n", "[stimuli] size: '8000x6000': width and height must be even, 160 to 3840"),
    ("[sentences]\ndraw = 5\ncorpus = '../../elsewhere'\n", "study.toml:3: [sentences] corpus: '../../elsewhere' leaves"),
    ("[sentences]\ndraw = 5\nids = ['a:1']\n", "[sentences] needs exactly one of draw, ids, texts, recordings, genea (it has draw, ids)"),
    ("[sentences]\ndraw = 0\ntexts = ['hello there']\n", "[sentences] texts: ground truth needs test sentences"),
    ("[study]\nsentences_per_participant = 9\n[sentences]\ndraw = 5\n",
     "study.toml:2: [study] sentences_per_participant: must be 1 to 5"),
    ("[platform]\nreward = 1.5\n", "study.toml:2: [platform] reward: must be a str"),
    ("[platform]\nreward = 'a lot'\n", "study.toml:2: [platform] reward: reward = 'a lot'; US dollars as text"),
    ("[hit]\nreward = 'a lot'\n", "study.toml:2: [hit] reward: reward = 'a lot'; US dollars as text"),
    ("[hit]\nreward = '1.00'\n[platform]\nname = 'mturk'\n", "[hit] is the old name of [platform], and the file has both"),
    ("[study]\ndesign = 'sliders'\n", "study.toml:2: [study] design: no design 'sliders'; the designs are likert"),
    ("[study]\ndesign = 3\n", "study.toml:2: [study] design: must be a str"),
    ("[platform]\nname = 'upwork'\n", "study.toml:2: [platform] name: no platform 'upwork'; the platforms are mturk"),
    ("[questionnaire]\nshuffle = true\n", "study.toml:2: [questionnaire] shuffle: unknown key; [questionnaire] has "
                                         "attention_checks, impressions"),
    ("[exclusions]\nmin_yes = 1\n", "study.toml:2: [exclusions] min_yes: unknown key; [exclusions] has one_hit_per_worker, "
                                   "instructed_response"),
    ("[study\nseed = 1\n", "not valid TOML"),
]


@pytest.mark.parametrize("text, message", MISTAKES, ids=[m[1][:40] for m in MISTAKES])
def test_mistakes_are_one_line_naming_the_key(tmp_path, capsys, text, message):
    path = write(tmp_path, text if "[sentences]" in text or "TOML" in message else text + "[sentences]\ndraw = 5\n")
    with pytest.raises(UserError) as caught:
        load_study(path)
    assert message in str(caught.value).replace(str(tmp_path) + "/", "") and "\n" not in str(caught.value)
    assert main(["study", "check", str(path)]) == 2
    lines = capsys.readouterr().err.splitlines()  # one error line (after the warning about an old [hit])
    assert [line.startswith("gesture-study: error:") for line in lines] == [False] * (len(lines) - 1) + [True]
    assert all("warning: " in line and "[hit] is now [platform]" in line for line in lines[:-1])


def test_paths_inside_the_folder_and_missing_files(tmp_path):
    (tmp_path / "data").mkdir()
    study = load_study(write(tmp_path, "[sentences]\ndraw = 5\ncorpus = 'data'\n[methods]\ncheckpoint = 'data/m.pt'\n"))
    assert study.corpus == (tmp_path / "data").resolve() and study.checkpoint == (tmp_path / "data" / "m.pt").resolve()
    with pytest.raises(UserError, match="no such study file; `gesture-study study init"):
        load_study(tmp_path / "none.toml")
    with pytest.raises(UserError, match="is a folder"):
        load_study(tmp_path)


def test_a_negative_seed_is_refused(tmp_path):
    with pytest.raises(UserError, match=r"study.toml:2: \[study\] seed: must be 0 or more"):
        load_study(write(tmp_path, "[study]\nseed = -1\n[sentences]\ndraw = 5\n"))
