"""2D -> 3D lifting: the depths of the upper body's joints from their image positions (the paper's
Section VI, after its public converter).

The network is the paper's: x, y of 7 joints (neck, shoulders, elbows, wrists) in, their depths
out, fully connected 14 -> 30 -> 20 -> 7 with batch norm and ReLU after the two hidden layers.
Poses are normalised as the converter does: origin at the shoulders' midpoint, one shoulder
distance as the unit, turned about the vertical to face the camera (3D), and 2D poses are the 3D
ones seen straight on (x, y). Training augments each pose with a copy turned by up to +-20 degrees
about the vertical and a copy with uniform joint noise, as the converter did.

Data: the synthetic corpus's 3D truth (every corpus `corpus make` writes has it) or CMU Panoptic
`hdPose3d_stage1` files (`load_panoptic`). The weights are kept as plain arrays with batch norm
folded into the layers (`LiftWeights`), so lifting needs numpy only; torch is needed to train.
The nose, which the network does not lift, is put `nose_depth` in front of the neck (the training
data's mean). `gesture-study robot lift-eval` compares the network with two baselines on held-out
poses: each joint's mean depth, and the depths of the nearest training pose in 2D.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from core.errors import UserError
from core.paths import atomic_output
from core.skeleton import L_ELBOW, L_SHOULDER, L_WRIST, NECK, NOSE, R_ELBOW, R_SHOULDER, R_WRIST

LIFTED = (NECK, R_SHOULDER, R_ELBOW, R_WRIST, L_SHOULDER, L_ELBOW, L_WRIST)  # the network's 7 joints
DEFAULT_WEIGHTS = "lifting_default.npz"


@dataclass(frozen=True)
class LiftConfig:
    hidden: tuple[int, int] = (30, 20)  # the paper's layer sizes
    epochs: int = 20
    batch_size: int = 1024
    learning_rate: float = 3e-3
    rotation_deg: float = 20.0  # augmentation: turned about the vertical by up to this
    noise: float = 0.1  # augmentation: uniform joint noise up to this share of the poses' spread
    frame_step: int = 2  # every second frame (neighbouring frames are nearly the same pose)
    seed: int = 0


def _check_finite(points: np.ndarray, what: str) -> None:
    if not np.isfinite(points).all():
        raise ValueError(f"{what} has missing (NaN or infinite) joints; fill them in before lifting")


def normalise_3d(poses: np.ndarray) -> np.ndarray:
    """(N, 7, 3) in LIFTED order -> origin at the shoulders' midpoint, shoulder distance 1, facing
    the camera (the shoulder line turned onto x about the vertical)."""
    poses = np.asarray(poses, dtype=np.float64)
    right, left = poses[:, 1], poses[:, 4]
    middle = (right + left) / 2
    width = np.linalg.norm(left - right, axis=1)
    if not (width > 1e-9).all():
        raise ValueError("a pose has its two shoulders in one place; it cannot be normalised")
    centred = (poses - middle[:, None]) / width[:, None, None]
    line = left - right
    angle = np.arctan2(line[:, 2], line[:, 0])  # the turn about y that brings the line onto +x
    return rotate_about_vertical(centred, angle)


def rotate_about_vertical(poses: np.ndarray, angle) -> np.ndarray:
    """Turn (N, J, 3) poses by `angle` (per pose) about the vertical (y), x toward z."""
    c, s = np.cos(angle), np.sin(angle)
    c, s = np.broadcast_to(c, len(poses))[:, None], np.broadcast_to(s, len(poses))[:, None]
    x, y, z = poses[..., 0], poses[..., 1], poses[..., 2]
    return np.stack([c * x + s * z, y, -s * x + c * z], axis=-1)


def normalise_2d(xy: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(N, 7, 2) -> (normalised poses, the shoulders' midpoints, the shoulder distances)."""
    xy = np.asarray(xy, dtype=np.float64)
    middle = (xy[:, 1] + xy[:, 4]) / 2
    width = np.linalg.norm(xy[:, 4] - xy[:, 1], axis=1)
    width = np.where(width > 1e-6, width, 1.0)  # a degenerate 2D pose lifts to something, not NaN
    return (xy - middle[:, None]) / width[:, None, None], middle, width


@dataclass
class LiftWeights:
    """The network's layers with batch norm folded in: y = relu(relu(x W1 + b1) W2 + b2) W3 + b3."""

    w1: np.ndarray
    b1: np.ndarray
    w2: np.ndarray
    b2: np.ndarray
    w3: np.ndarray
    b3: np.ndarray
    nose_depth: float  # the nose in front of the neck, in shoulder distances (the data's mean)
    meta: dict

    def depths(self, xy: np.ndarray) -> np.ndarray:
        """Normalised 2D poses (N, 7, 2) -> depths (N, 7)."""
        h = np.maximum(xy.reshape(len(xy), -1) @ self.w1 + self.b1, 0)
        h = np.maximum(h @ self.w2 + self.b2, 0)
        return h @ self.w3 + self.b3

    def save(self, path: str | Path) -> Path:
        path = Path(path)
        with atomic_output(path) as tmp, open(tmp, "wb") as f:  # a file object: numpy appends no .npz
            np.savez(f, **{k: getattr(self, k) for k in ("w1", "b1", "w2", "b2", "w3", "b3")},
                     nose_depth=self.nose_depth, meta=json.dumps(self.meta))
        return path

    @classmethod
    def load(cls, path: str | Path | None = None) -> "LiftWeights":
        """Weights from a file `save` wrote; the shipped default when `path` is None."""
        source = resources.files("robot_sim").joinpath(DEFAULT_WEIGHTS) if path is None else Path(path)
        try:
            with source.open("rb") as f, np.load(f) as d:
                arrays = {k: d[k].astype(np.float64) for k in ("w1", "b1", "w2", "b2", "w3", "b3")}
                return cls(**arrays, nose_depth=float(d["nose_depth"]), meta=json.loads(str(d["meta"])))
        except FileNotFoundError as err:
            raise UserError(f"{source}: no lifting weights here; train them with `gesture-study robot lift-train`") from err
        except (KeyError, ValueError, OSError) as err:
            raise UserError(f"{source}: not lifting weights `gesture-study robot lift-train` wrote ({err})") from err


def lift(poses2d: np.ndarray, weights: LiftWeights | None = None) -> np.ndarray:
    """Body-coordinate 2D poses (T, 8, 2) -> 3D poses (T, 8, 3) in the same units and place, the
    depth z toward the camera from the shoulders' midpoint.

    >>> poses = np.zeros((1, 8, 2)); poses[0, :, 0] = [0, 0, -.5, -.6, -.6, .5, .6, .6]
    >>> poses[0, :, 1] = [.45, 0, 0, -.75, -1.4, 0, -.75, -1.4]
    >>> lift(poses).shape
    (1, 8, 3)
    """
    weights = weights or default_weights()
    poses2d = np.asarray(poses2d, dtype=np.float64)
    if poses2d.ndim != 3 or poses2d.shape[1:] != (8, 2):
        raise ValueError(f"2D poses must have shape (T, 8, 2), got {poses2d.shape}")
    _check_finite(poses2d, "a 2D pose")
    normalised, _, width = normalise_2d(poses2d[:, LIFTED])
    depth = weights.depths(normalised) * width[:, None]
    out = np.zeros(poses2d.shape[:2] + (3,))
    out[..., :2] = poses2d
    out[:, LIFTED, 2] = depth
    out[:, NOSE, 2] = depth[:, 0] + weights.nose_depth * width
    return out


_DEFAULT: list[LiftWeights] = []


def default_weights() -> LiftWeights:
    """The shipped weights, loaded once."""
    if not _DEFAULT:
        _DEFAULT.append(LiftWeights.load())
    return _DEFAULT[0]


def training_poses(corpus_dir: str | Path, split: str, frame_step: int = 2, keep=None) -> tuple[np.ndarray, float]:
    """The synthetic corpus's 3D truth of one split: normalised (N, 7, 3) poses and the nose's mean
    depth in front of the neck (shoulder distances); `keep`: which speakers' (`speaker_of`), all by default."""
    from model.synthetic.corpus import load_truth

    truth = load_truth(corpus_dir, split)
    good = [c.poses3d[::frame_step] for c in truth.values() if not c.bad and (keep is None or keep(speaker_of(c.vid)))]
    if not good:
        raise UserError(f"{corpus_dir}: no good shots in the {split} split's truth to learn depths from")
    poses = np.concatenate(good).astype(np.float64)
    width = np.linalg.norm(poses[:, L_SHOULDER] - poses[:, R_SHOULDER], axis=1)
    return normalise_3d(poses[:, LIFTED]), float(np.mean((poses[:, NOSE, 2] - poses[:, NECK, 2]) / width))


def augment(poses: np.ndarray, config: LiftConfig, rng: np.random.Generator) -> np.ndarray:
    """The poses, a copy turned about the vertical and a copy with joint noise (the converter's)."""
    turned = rotate_about_vertical(poses, np.radians(rng.uniform(-config.rotation_deg, config.rotation_deg, len(poses))))
    noisy = poses + rng.uniform(0, config.noise * poses.std(), poses.shape)
    noisy = noisy - (noisy[:, 1:2] + noisy[:, 4:5]) / 2  # the origin stays at the shoulders' midpoint
    return np.concatenate([poses, turned, noisy])


def train_lifting(poses: np.ndarray, nose_depth: float, config: LiftConfig = LiftConfig(), progress: bool = True,
                  source: str = "") -> LiftWeights:
    """Train the paper's network on normalised 3D poses (N, 7, 3); returns folded weights."""
    import torch
    from tqdm import tqdm

    rng = np.random.default_rng(config.seed)
    torch.manual_seed(config.seed)
    data = augment(poses, config, rng)
    x = torch.tensor(data[..., :2].reshape(len(data), -1), dtype=torch.float32)
    y = torch.tensor(data[..., 2], dtype=torch.float32)
    h1, h2 = config.hidden
    net = torch.nn.Sequential(torch.nn.Linear(14, h1), torch.nn.BatchNorm1d(h1), torch.nn.ReLU(),
                              torch.nn.Linear(h1, h2), torch.nn.BatchNorm1d(h2), torch.nn.ReLU(),
                              torch.nn.Linear(h2, 7))
    optimiser = torch.optim.Adam(net.parameters(), lr=config.learning_rate)
    schedule = torch.optim.lr_scheduler.CosineAnnealingLR(optimiser, config.epochs)
    generator = torch.Generator().manual_seed(config.seed)
    for _ in tqdm(range(config.epochs), desc="lifting", unit="epoch", disable=not progress):
        net.train()
        for batch in torch.randperm(len(x), generator=generator).split(config.batch_size):
            if len(batch) < 2:
                continue  # batch norm needs two samples
            loss = torch.nn.functional.mse_loss(net(x[batch]), y[batch])
            optimiser.zero_grad()
            loss.backward()
            optimiser.step()
        schedule.step()
    net.eval()
    return _fold(net, nose_depth, {"config": asdict(config), "source": source, "poses": int(len(poses))})


def _fold(net, nose_depth: float, meta: dict) -> LiftWeights:
    """Batch norm (eval mode) folded into the linear layer before it."""
    layers = []
    modules = list(net)
    for linear, norm in ((modules[0], modules[1]), (modules[3], modules[4])):
        scale = (norm.weight / (norm.running_var + norm.eps).sqrt()).detach().numpy().astype(np.float64)
        w = linear.weight.detach().numpy().T.astype(np.float64) * scale
        b = (linear.bias.detach().numpy() - norm.running_mean.detach().numpy()) * scale + norm.bias.detach().numpy()
        layers += [w, b]
    layers += [modules[6].weight.detach().numpy().T.astype(np.float64), modules[6].bias.detach().numpy().astype(np.float64)]
    return LiftWeights(*layers, nose_depth=nose_depth, meta=meta)


ARM_JOINTS = (2, 3, 5, 6)  # the elbows and wrists in LIFTED order: the shoulders and neck lie at depth 0 by
# construction (normalise_3d), so an error over every joint is diluted by three that cannot be wrong
NOISE_2D = 0.05  # shoulder widths: the 2D input's joints moved by this much (standard deviation), as a pose
# estimator's would be


def evaluate_lifting(weights: LiftWeights, train: np.ndarray, test: np.ndarray, noise: float = NOISE_2D,
                     seed: int = 0) -> dict[str, dict[str, float]]:
    """Depth error (shoulder widths) on normalised held-out poses: the network against each joint's
    mean depth and the nearest training pose in 2D. Per guess: over the elbows and wrists (`arm`,
    the headline, with its 90th percentile `arm_p90`), over every joint (`every`), and over the
    arms again with the 2D input's joints moved by Gaussian `noise` (`arm_noisy`)."""
    from scipy.spatial import cKDTree

    truth = test[..., 2]
    tree = cKDTree(train[..., :2].reshape(len(train), -1))
    noisy = test[..., :2] + np.random.default_rng([seed, 0x2D]).normal(0, noise, test[..., :2].shape)
    mean_depth = np.broadcast_to(train[..., 2].mean(axis=0), truth.shape)

    def guesses(seen):
        return {"lifting network": weights.depths(seen), "mean depth": mean_depth,
                "nearest training pose in 2D": train[tree.query(seen.reshape(len(seen), -1))[1], :, 2]}

    clean, moved = guesses(test[..., :2]), guesses(noisy)
    table = {}
    for name in clean:
        error, noisy_error = np.abs(clean[name] - truth), np.abs(moved[name] - truth)
        table[name] = {"arm": float(error[:, ARM_JOINTS].mean()), "arm_p90": float(np.percentile(error[:, ARM_JOINTS], 90)),
                       "every": float(error.mean()), "arm_noisy": float(noisy_error[:, ARM_JOINTS].mean())}
    return table


def speaker_of(vid: str) -> str:
    """A clip's speaker: the synthetic corpus names them (`synth0003_speaker07`); a TED video has one."""
    return vid.rsplit("_speaker", 1)[1] if "_speaker" in vid else vid


def held_out_speakers(corpus_dir: str | Path, n: int = 3, config: LiftConfig = LiftConfig(), progress: bool = True):
    """The network trained afresh without `n` speakers (the last by name of those with good shots in
    both splits) and tested on their
    held-out poses: how it lifts people it never saw. Returns (the speakers, the evaluation, the
    number of test poses)."""
    from model.synthetic.corpus import load_truth

    def good(split):
        return {speaker_of(c.vid) for c in load_truth(corpus_dir, split).values() if not c.bad}

    speakers = sorted(good("train") & good("test"))  # those with poses to train on and to test
    if not 1 <= n < len(speakers):
        raise UserError(f"{{param}} must be 1 to {len(speakers) - 1} (the corpus has {len(speakers)} speakers "
                        "with good shots in both splits)", param="held_out_speakers")
    unseen = set(speakers[-n:])
    train, nose = training_poses(corpus_dir, "train", config.frame_step, keep=lambda s: s not in unseen)
    test, _ = training_poses(corpus_dir, "test", config.frame_step, keep=lambda s: s in unseen)
    weights = train_lifting(train, nose, config, progress=progress, source=f"{corpus_dir} without {sorted(unseen)}")
    return sorted(unseen), evaluate_lifting(weights, train, test), len(test)


PANOPTIC_JOINTS = {"neck": 0, "body_centre": 2, "left_shoulder": 3, "left_elbow": 4, "left_wrist": 5,
                   "right_shoulder": 9, "right_elbow": 10, "right_wrist": 11}  # joints15, as the converter reads them


def load_panoptic(folder: str | Path, min_confidence: float = 0.1) -> np.ndarray:
    """Every body of every `hdPose3d_stage1` JSON file under `folder` (frames of CMU Panoptic's
    `{"bodies": [{"joints15": [x, y, z, confidence] * 15}]}`) as normalised (N, 7, 3) poses.

    Panoptic's vertical axis points down; which way is up is read from the data (the neck above the
    body centre), so a file written either way is read the right way up. Bodies with a joint below
    `min_confidence` are left out."""
    folder = Path(folder)
    files = sorted(p for p in folder.rglob("*.json") if "hdPose3d_stage1" in str(p.relative_to(folder.parent)))
    if not files:
        raise UserError(f"{folder}: no hdPose3d_stage1 JSON files under it (CMU Panoptic's 3D poses)")
    order = [PANOPTIC_JOINTS[k] for k in ("neck", "right_shoulder", "right_elbow", "right_wrist", "left_shoulder",
                                          "left_elbow", "left_wrist")]
    bodies, centres = [], []
    for path in files:
        try:
            frame = json.loads(path.read_text())
            for body in frame.get("bodies", []):
                joints = np.asarray(body["joints15"], dtype=np.float64).reshape(15, 4)
                if (joints[order + [PANOPTIC_JOINTS["body_centre"]], 3] >= min_confidence).all():
                    bodies.append(joints[order, :3])
                    centres.append(joints[PANOPTIC_JOINTS["body_centre"], :3])
        except (ValueError, KeyError, TypeError) as err:
            raise UserError(f"{path}: not a Panoptic hdPose3d_stage1 frame ({err})") from err
    if not bodies:
        raise UserError(f"{folder}: no body with every upper-body joint seen (confidence >= {min_confidence})")
    poses, centres = np.stack(bodies), np.stack(centres)
    if np.mean(poses[:, 0, 1] - centres[:, 1]) < 0:  # y points down: turn half a turn about x
        poses = poses * np.array([1.0, -1.0, -1.0])
    return normalise_3d(poses)
