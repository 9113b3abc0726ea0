"""Stimulus sets on a Dask cluster (study.cluster): byte for byte the set a serial build makes,
whether the cluster is local or a scheduler's address; a worker killed with kill -9 mid-video
and a client killed and rerun lose nothing and double nothing; what a worker lacks is one line."""

import json
import os
import signal
import subprocess
import sys

import pytest

from core.errors import UserError
from study.cluster import _check_worker, _version, parse_cluster
from study.stimulus_set import build_stimuli, read_manifest, sha256
from test_stimulus_set import make_study
from tests_helpers import alive, living_descendants, wait_for

METHODS = ("proposed", "nearest_neighbour", "random", "manual")


@pytest.fixture(scope="module")
def serial_set(small_corpus, tmp_path_factory):
    """The study's set built in this process, one video after another: (study, folder, cache)."""
    from conftest import cache_at

    study = make_study(small_corpus, "cluster_set", methods=METHODS, sentences="draw = 2")
    out = tmp_path_factory.mktemp("serial") / "set"
    with cache_at(tmp_path_factory.mktemp("cache")) as cache:
        build_stimuli(study, out, progress=False, log=lambda *a: None)
    return study, out, cache


def same_set(a, b) -> None:
    """Two folders hold the same stimulus set: equal manifests, every file's sha256 equal and true."""
    first, second = read_manifest(a), read_manifest(b)
    assert first == second and first["complete"] and len(first["stimuli"]) == 2 * len(METHODS)
    assert sorted(p.name for p in a.iterdir()) == sorted(p.name for p in b.iterdir())
    for entry in second["stimuli"]:
        assert sha256(b / entry["video"]) == entry["sha256"] == sha256(a / entry["video"])


def test_a_local_cluster_and_a_schedulers_address_make_the_serial_set(serial_set, tmp_path, monkeypatch):
    """`--cluster local:2`, and the docs' workstations: `dask scheduler` and `dask worker` started
    as commands, the build given the scheduler's address."""
    study, serial, cache = serial_set
    monkeypatch.setenv("GESTURE_STUDY_CACHE", str(cache))
    lines = []
    build_stimuli(study, tmp_path / "local", progress=False, log=lines.append, cluster=2)
    same_set(serial, tmp_path / "local")
    assert any("2 workers, 2 threads" in line for line in lines)

    dask = [sys.executable, "-m", "dask"]
    address_file = tmp_path / "scheduler.json"
    started = [subprocess.Popen(dask + ["scheduler", "--port", "0", "--no-dashboard", "--scheduler-file",
                                        str(address_file)], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    try:
        wait_for(lambda: address_file.exists() and address_file.stat().st_size > 0, "the scheduler's address")
        address = json.loads(address_file.read_text())["address"]
        started.append(subprocess.Popen(dask + ["worker", address, "--nthreads", "1", "--nworkers", "2",
                                                "--no-dashboard"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        from distributed import Client

        with Client(address) as client:
            client.wait_for_workers(2, timeout=120)
        lines = []
        build_stimuli(study, tmp_path / "address", progress=False, log=lines.append, cluster=address)
    finally:
        for process in reversed(started):
            process.terminate()
            process.wait(timeout=60)
    same_set(serial, tmp_path / "address")
    assert any(f"cluster {address}: 2 workers, 2 threads" in line for line in lines)
    assert not list((tmp_path / "address").glob(".cluster-*"))  # the client's mark is gone


def family_with_an_encoder(pid):
    """The build's processes once one of its workers is encoding (has ffmpeg as a child)."""
    def encoder_parent():
        for child in living_descendants(pid):
            try:
                if "ffmpeg" in open(f"/proc/{child}/cmdline", "rb").read().decode(errors="replace"):
                    return int(open(f"/proc/{child}/stat").read().split(") ")[1].split()[1])
            except OSError:
                continue
        return None

    found = []
    wait_for(lambda: found.append(encoder_parent()) or found[-1] is not None, "a worker encoding a video")
    return found[-1], living_descendants(pid)


def test_killed_workers_and_a_killed_client_lose_nothing_and_double_nothing(serial_set, tmp_path):
    """kill -9 of a worker while it encodes: the scheduler gives its video to another and the set
    comes out whole. kill -9 of the client: its local workers and their encoders end with it, and
    a rerun finishes the set, every entry hash-true, each video once."""
    study, serial, cache = serial_set
    command = [sys.executable, "-m", "cli.main", "stimuli", "build", str(study.path), "--cluster", "local:2"]
    env = {**os.environ, "GESTURE_STUDY_CACHE": str(cache)}

    out = tmp_path / "worker_killed"
    process = subprocess.Popen(command + ["--out", str(out)], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    worker, _ = family_with_an_encoder(process.pid)
    os.kill(worker, signal.SIGKILL)
    stdout, stderr = process.communicate(timeout=600)
    assert process.returncode == 0, stderr.decode()[-2000:]
    same_set(serial, out)

    out = tmp_path / "client_killed"
    process = subprocess.Popen(command + ["--out", str(out)], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    _, family = family_with_an_encoder(process.pid)
    os.kill(process.pid, signal.SIGKILL)
    process.wait()
    wait_for(lambda: not any(alive(pid) for pid in family), "the local workers' end", limit=120)
    recorded = read_manifest(out)["stimuli"]
    assert len(recorded) < 2 * len(METHODS)
    for entry in recorded:  # what the manifest names is whole
        assert sha256(out / entry["video"]) == entry["sha256"]
    rerun = subprocess.run(command + ["--out", str(out)], env=env, capture_output=True, text=True, timeout=600)
    assert rerun.returncode == 0, rerun.stderr[-2000:]
    same_set(serial, out)
    assert not list(out.glob("*.part"))
    manifest = json.loads((out / "manifest.json").read_text())
    assert len({e["video"] for e in manifest["stimuli"]}) == len(manifest["stimuli"])


def test_what_a_worker_lacks_and_a_wrong_address_are_one_line(tmp_path, capsys):
    from cli.main import main

    mark = tmp_path / ".cluster-abc"
    assert "cannot see the output folder" in _check_worker(str(tmp_path), "abc", _version())
    mark.write_text("")
    assert _check_worker(str(tmp_path), "abc", _version()) is None
    assert "install the same version on every worker" in _check_worker(str(tmp_path), "abc", "0.0.1/1")
    for text, says in (("local:0", "local:N takes 1 to 256 workers"), ("local:x", "local:N takes 1 to 256 workers"),
                       ("somewhere", "give local:N or the scheduler's address")):
        with pytest.raises(UserError, match=says):
            parse_cluster(text)
    study = tmp_path / "s.toml"
    study.write_text('[study]\nseed = 1\nsentences_per_participant = 1\n[sentences]\ntexts = ["hello there"]\n[methods]\nnames = ["manual"]\n')
    assert main(["stimuli", "build", str(study), "--out", str(tmp_path / "o"), "--cluster", "local:2",
                 "--workers", "2"]) == 2
    assert "--workers and --cluster both say where videos are encoded" in capsys.readouterr().err
    assert main(["stimuli", "build", str(study), "--out", str(tmp_path / "o"), "--cluster", "tcp://127.0.0.1:9"]) == 2
    assert "--cluster tcp://127.0.0.1:9: no Dask scheduler answers there" in capsys.readouterr().err


def test_the_docs_slurm_cluster_runs_against_dask_jobqueue(monkeypatch):
    """The docs' SLURM example, run with dask-jobqueue's real SLURMCluster (its scheduler starts
    here; no job is submitted): its arguments are dask-jobqueue's, its jobs start one-thread
    workers in the toolkit's environment, and the build is given the scheduler's address."""
    import re
    from pathlib import Path

    import dask_jobqueue

    import study.stimulus_set
    import study.study_file

    text = (Path(__file__).parents[1] / "docs" / "study.md").read_text()
    [example] = [block for block in re.findall(r"^```python\n(.*?)^```", text, re.M | re.S) if "SLURMCluster" in block]
    seen = {}

    class Cluster(dask_jobqueue.SLURMCluster):
        def __init__(self, *args, **kwargs):
            super().__init__(*args, scheduler_options={"dashboard_address": None}, **kwargs)

        def scale(self, n=None, jobs=0, **kwargs):  # no sbatch here: the job script is what it would submit
            if jobs:
                seen["script"], seen["jobs"] = self.job_script(), jobs

    monkeypatch.setattr(dask_jobqueue, "SLURMCluster", Cluster)
    monkeypatch.setattr(study.study_file, "load_study", lambda path: f"study from {path}")
    monkeypatch.setattr(study.stimulus_set, "build_stimuli",
                        lambda study, out, cluster: seen.update(study=study, out=out, cluster=cluster))
    exec(example, {})
    assert seen["jobs"] == 4 and seen["study"] == "study from study.toml" and seen["out"] == "/shared/stimuli"
    assert seen["cluster"].startswith("tcp://")
    script = seen["script"]
    assert "source /shared/gesture-study/.venv/bin/activate" in script and "--nthreads 1" in script
    assert "--nworkers 8" in script and "#SBATCH -t 02:00:00" in script and seen["cluster"] in script


def test_a_studys_mistake_is_one_line_before_any_cluster_starts(small_corpus, tmp_path, monkeypatch, capsys):
    """A sentence the corpus lacks is said at once, not after a cluster is started (or, at an
    address nobody answers, after waiting for it)."""
    import study.cluster
    from cli.main import main

    def no_cluster(*args):
        raise AssertionError("a cluster was started before the study's sentences were read")

    monkeypatch.setattr(study.cluster, "encoders", no_cluster)
    path = make_study(small_corpus, "mistake", methods=("manual",), sentences='ids = ["no_such_clip"]', per=1).path
    assert main(["stimuli", "build", str(path), "--out", str(tmp_path / "o"), "--cluster", "tcp://127.0.0.1:9"]) == 2
    assert "'no_such_clip' not in the corpus's test split" in capsys.readouterr().err
