"""Shared fixtures: hand-built TED-format clips and a small synthetic corpus."""

import contextlib
import io
import os
import pickle

if os.environ.get("PYTEST_XDIST_WORKER_COUNT"):
    # each of `./dev test`'s workers gets its share of the cores for BLAS and torch (and the programs
    # it starts), set before numpy and torch load: workers that each spin a thread on every core slow
    # one another down (a remeasure that trains took 140 s where it takes 43 s alone)
    os.environ.setdefault("OMP_NUM_THREADS", str(max(1, (os.cpu_count() or 1) // int(os.environ["PYTEST_XDIST_WORKER_COUNT"]))))

import numpy as np
import pytest

# `./dev test` runs the tests on every core (pytest-xdist). A module's tests stay on one worker, so
# its module-scoped fixtures are made once; the modules that use the default 8 h corpus in a cache
# of their own (`fresh_cache`, `quick_demo`) all go to one worker, which makes that corpus and the
# quick demo once, and they run first: the longest share starts soonest.
SHARED_CORPUS_FIXTURES = {"fresh_cache", "quick_demo"}
SHARED_CORPUS_MODULES = ("tests/test_demo.py", "tests/test_demo_designs.py", "tests/test_docs.py")


def _module(nodeid: str) -> str:
    return nodeid.split("::")[0]


def pytest_collection_modifyitems(config, items):
    users = {_module(item.nodeid) for item in items if SHARED_CORPUS_FIXTURES & set(getattr(item, "fixturenames", ()))}
    if users - set(SHARED_CORPUS_MODULES):
        raise pytest.UsageError(f"{', '.join(sorted(users - set(SHARED_CORPUS_MODULES)))} uses the shared corpus: "
                                "add it to SHARED_CORPUS_MODULES in tests/conftest.py")
    items.sort(key=lambda item: _module(item.nodeid) not in SHARED_CORPUS_MODULES)  # stable


@pytest.hookimpl(optionalhook=True)
def pytest_xdist_make_scheduler(config, log):
    """Work units of one module each, but one for all of SHARED_CORPUS_MODULES, in collection order."""
    from xdist.scheduler import LoadScopeScheduling

    class ByModule(LoadScopeScheduling):
        def _split_scope(self, nodeid):
            module = _module(nodeid)
            return "shared corpus" if module in SHARED_CORPUS_MODULES else module

    config.option.loadscopereorder = False  # keep the order above (the longest share first)
    return ByModule(config, log)


def pixels_from_body(poses: np.ndarray, neck_px=(640.0, 300.0), shoulder_px=200.0) -> np.ndarray:
    """Body coordinates (T, 8, 2), y up, shoulder width 1 -> pixel skeleton rows (T, 24), conf 0.9.

    The inverse of the loader's normalisation, written independently for the tests.
    """
    x = neck_px[0] + shoulder_px * poses[..., 0]
    y = neck_px[1] - shoulder_px * poses[..., 1]
    conf = np.full(x.shape, 0.9)
    return np.stack([x, y, conf], axis=-1).reshape(len(poses), 24)


def gesturing_poses(n_frames: int, fps: float = 25.0, phase: float = 0.0, times=None) -> np.ndarray:
    """A plausible facing-front upper body whose wrists move smoothly, shoulder width exactly 1.

    Frame i shows time i / fps, or `times[i]` when given.
    """
    t = np.arange(n_frames) / fps if times is None else np.asarray(times)
    n_frames = len(t)
    poses = np.zeros((n_frames, 8, 2))
    poses[:, 0] = [0.0, 0.5]  # nose
    poses[:, 2] = [-0.5, 0.0]  # right shoulder (image left)
    poses[:, 5] = [0.5, 0.0]
    poses[:, 3] = [-0.7, -0.6]
    poses[:, 6] = [0.7, -0.6]
    poses[:, 4, 0] = -0.5 + 0.3 * np.sin(2 * np.pi * 0.5 * t + phase)
    poses[:, 4, 1] = -0.9 + 0.4 * np.sin(2 * np.pi * 0.7 * t + phase)
    poses[:, 7, 0] = 0.5 - 0.3 * np.sin(2 * np.pi * 0.4 * t)
    poses[:, 7, 1] = -0.9 + 0.3 * np.cos(2 * np.pi * 0.6 * t)
    return poses


def make_clip(vid="talk", start_frame=100, n_frames=150, words=None, poses=None, rows=None):
    if rows is None:
        rows = pixels_from_body(gesturing_poses(n_frames) if poses is None else poses)
    if words is None:
        words = [["hello", start_frame + 5, start_frame + 15], ["world", start_frame + 20, start_frame + 40]]
    return {
        "vid": vid,
        "start_frame_no": start_frame,
        "end_frame_no": start_frame + len(rows),
        "words": words,
        "skeletons": [list(map(float, r)) for r in rows],
    }


def write_pickle(path, videos):
    with open(path, "wb") as f:
        pickle.dump(videos, f)
    return path


@pytest.fixture(scope="session")
def small_corpus(tmp_path_factory):
    """A small synthetic corpus (0.25 h), made once per test session."""
    from model.synthetic.corpus import SyntheticConfig, make_corpus

    out = tmp_path_factory.mktemp("corpus") / "synthetic"
    make_corpus(out, SyntheticConfig(hours=0.25, seed=7, bad_shot_share=0.3), progress=False)
    return out


@contextlib.contextmanager
def cache_at(folder):
    """$GESTURE_STUDY_CACHE pointed at `folder` inside the block."""
    old = os.environ.get("GESTURE_STUDY_CACHE")
    os.environ["GESTURE_STUDY_CACHE"] = str(folder)
    try:
        yield folder
    finally:
        os.environ.pop("GESTURE_STUDY_CACHE") if old is None else os.environ.update(GESTURE_STUDY_CACHE=old)


@pytest.fixture(scope="session")
def fresh_cache(tmp_path_factory):
    """A cache folder of its own for the tests that use the default 8 h corpus, as a fresh machine
    has (the corpus is made once per session, by the first test that needs it)."""
    return tmp_path_factory.mktemp("fresh_cache")


@pytest.fixture(scope="session")
def quick_demo(tmp_path_factory, fresh_cache):
    """`gesture-study demo --quick` run once per session: (output folder, exit code, its stdout)."""
    from cli.main import main

    out = tmp_path_factory.mktemp("quick_demo") / "out"
    text = io.StringIO()
    with cache_at(fresh_cache), contextlib.redirect_stdout(text):
        code = main(["demo", "--quick", "--out", str(out)])
    return out, code, text.getvalue()


@pytest.fixture(scope="session")
def postgres_cluster():
    """A PostgreSQL server the tests start (`postgres.Cluster`), or a skip saying why it cannot run."""
    from postgres import Cluster, postgres_missing

    why = postgres_missing()
    if why:
        pytest.skip(why)
    cluster = Cluster()
    yield cluster
    cluster.stop()


@pytest.fixture(params=["sqlite", "postgresql"])
def database(request):
    """The study server's database, once each way: None (SQLite, the file in the batch folder) and
    a new, empty PostgreSQL database's URL."""
    if request.param == "sqlite":
        return None
    return request.getfixturevalue("postgres_cluster").create()
