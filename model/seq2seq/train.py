"""Training the proposed network (the paper's Section IV-C).

Adam (lr 1e-4 as the paper; the shipped model used 1e-3), batch 64, gradients clipped to (-5, 5);
the loss of `network.gesture_loss` (the paper's terms with the spread matched to the truth's by
default; `PAPER_LOSS` for the paper's own); against memorising, word dropout and noise on the seed
poses; a cosine learning-rate schedule; optionally a motion critic's term (`adversarial.py`,
`adversarial_weight`), which makes the network commit where MSE alone averages; validation loss
each epoch, and the epoch kept by the FGD of the whole validation clips generated as the test's are
(`validation.py`; the validation loss prefers damped motion), and every epoch's with `keep_epochs`;
optionally a moving average of the weights over the steps (`weight_average`) validated and saved
in their place; fine-tuning (`init`); resumable;
deterministic for a seed on the CPU; CUDA when present; several GPUs under `torchrun`
(DistributedDataParallel) with the same command.
"""

from __future__ import annotations

import math
import os
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import torch

from model.chunking import FPS
from model.corpus.windows import Samples, WindowConfig, make_samples
from model.errors import UserError
from model.pca import PAPER_CLIP, PosePCA, fit_training_poses
from model.seq2seq.adversarial import Critic
from model.seq2seq.checkpoint import FORMAT, STATE_FORMAT, VERSION, atomic_save, load_file, pca_to_tensors
from model.seq2seq.network import LOSS_TERMS, LossWeights, NetworkConfig, Seq2SeqGesture, gesture_loss
from model.seq2seq.vocabulary import SPECIALS, UNK, Vocabulary


@dataclass
class TrainConfig:
    epochs: int = 30
    batch_size: int = 64
    lr: float = 1e-4
    betas: tuple[float, float] = (0.9, 0.999)
    grad_clip: float = 5.0  # gradients clipped to (-clip, clip)
    seed: int = 0
    device: str = "auto"  # auto | cpu | cuda
    window: WindowConfig = field(default_factory=WindowConfig)
    loss: LossWeights = field(default_factory=LossWeights)
    n_components: int = 10
    pca_clip: dict = field(default_factory=lambda: dict(PAPER_CLIP))
    hidden: int = 200
    dropout: float = 0.1
    word_dropout: float = 0.2  # share of training words replaced by <unk> (against memorising sentences)
    seed_noise: float = 0.5  # noise on the seed poses, in each PCA component's standard deviations
    lr_schedule: str = "cosine"  # lr * (1 + cos(pi * epoch / epochs)) / 2, epoch by epoch; or "constant"
    select: str = "val_clip_fgd"  # the epoch kept: lowest "val_clip_fgd", "val_fgd" (`validation.py`) or "val_loss"
    adversarial_weight: float = 0.0  # the critic's term (`adversarial.py`); 0: no critic, as the paper
    critic_lr: float = 1e-4
    weight_average: float = 0.0  # decay of a moving average of the weights over the steps; 0: none

    def to_dict(self) -> dict:
        d = asdict(self)
        d["pca_clip"] = {str(k): list(v) for k, v in self.pca_clip.items()}
        d["betas"] = list(self.betas)
        return d


@dataclass
class Batches:
    """Encoded samples: word ids (N, L), lengths (N,), PCA poses (N, n + m, k)."""

    words: torch.Tensor
    lengths: torch.Tensor
    poses: torch.Tensor

    def __len__(self) -> int:
        return len(self.lengths)

    @classmethod
    def from_samples(cls, samples: Samples, vocabulary: Vocabulary, pca: PosePCA) -> "Batches":
        ids, lengths = vocabulary.batch(samples.words)
        return cls(torch.from_numpy(ids), torch.from_numpy(lengths), torch.from_numpy(pca.transform(samples.poses)))

    def take(self, index, device) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        lengths = self.lengths[index]
        width = int(lengths.max())
        return self.words[index, :width].to(device), lengths.to(device), self.poses[index].to(device)


def pick_device(name: str) -> torch.device:
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if name == "cuda" and not torch.cuda.is_available():
        raise UserError("--device cuda: no CUDA device is available here; use --device cpu or auto")
    if name not in ("cpu", "cuda"):
        raise UserError(f"--device must be auto, cpu or cuda, not {name!r}")
    return torch.device(name)


@dataclass
class Prepared:
    """What training needs from a corpus: the vocabulary, the PCA pose space, the embedding matrix
    (from `vector_source`) and the encoded windows (`val` is None without a validation split)."""

    vocabulary: Vocabulary
    pca: PosePCA
    embeddings: torch.Tensor
    vector_source: str
    train: Batches
    val: Batches | None


def prepare(corpus, config: TrainConfig, vectors=None) -> Prepared:
    """Vocabulary, PCA, embedding matrix and the encoded train/val windows of a corpus."""
    from model.wordvec import load_word_vectors

    train = make_samples(corpus.split("train"), config.window)
    val = make_samples(corpus.split("val"), config.window)
    if len(train) < config.batch_size:
        raise UserError(f"only {len(train)} training windows (need at least one batch of {config.batch_size}); "
                        "use a larger corpus or a smaller --batch-size")
    pca = fit_training_poses(corpus, config.n_components, config.pca_clip)
    vocabulary = Vocabulary.build(train.words)
    vectors = vectors if vectors is not None else load_word_vectors(vocabulary=vocabulary.words)
    embeddings = torch.from_numpy(vectors.lookup(vocabulary.words))
    embeddings[: len(SPECIALS)] = 0.0  # special tokens start at zero and are learnt
    return Prepared(vocabulary, pca, embeddings, vectors.source, Batches.from_samples(train, vocabulary, pca),
                    Batches.from_samples(val, vocabulary, pca) if len(val) else None)


@dataclass
class Processes:
    """This process's place among the training processes (one, or several under torchrun)."""

    rank: int = 0
    world: int = 1
    device: torch.device = torch.device("cpu")

    @property
    def main(self) -> bool:
        return self.rank == 0

    def wrap(self, module: torch.nn.Module) -> torch.nn.Module:
        """`module` itself, or wrapped for DistributedDataParallel under torchrun."""
        if self.world <= 1:
            return module
        from torch.nn.parallel import DistributedDataParallel

        return DistributedDataParallel(module, device_ids=[self.device.index] if self.device.type == "cuda" else None)


def start_processes(device_name: str) -> Processes:
    """The device, and under torchrun the process group (NCCL on GPUs, Gloo on CPUs)."""
    device = pick_device(device_name)
    world = int(os.environ.get("WORLD_SIZE", "1"))
    if world <= 1:
        return Processes(0, 1, device)
    import torch.distributed as dist

    rank, local_rank = int(os.environ["RANK"]), int(os.environ.get("LOCAL_RANK", "0"))
    if device.type == "cuda":
        device = torch.device("cuda", local_rank)
        torch.cuda.set_device(device)
    dist.init_process_group("nccl" if device.type == "cuda" else "gloo")
    return Processes(rank, world, device)


@dataclass
class Progress:
    """Where a run stands: the epochs done, the best score so far (in `select`'s measure), every epoch's record,
    and the checkpoint it started from (`--init`: its path, SHA-256 and epoch), if any."""

    epoch: int = 0
    best_val: float = math.inf
    history: list = field(default_factory=list)
    started_from: dict | None = None


def train(
    corpus,
    out: str | Path,
    config: TrainConfig = TrainConfig(),
    resume: bool = False,
    progress: bool = True,
    init: str | Path | None = None,
    keep_epochs: bool = False,
    vectors_path: str | Path | None = None,
    log=print,
) -> dict:
    """Train on a corpus (a `CorpusSource`, a path, or None for the default synthetic one); write
    the best checkpoint to `out` and the resumable training state to `out` + ".state"; `init`: start
    from a checkpoint's weights (fine-tuning; a fresh optimizer and epoch count); `keep_epochs`: also
    every epoch's checkpoint, as `out` with ".epochNN" before its suffix. Returns the history."""
    from model.corpus.source import CorpusSource
    from model.wordvec import load_word_vectors

    out = Path(out)
    state_path = out.with_name(out.name + ".state")
    if resume and not state_path.exists():
        raise UserError(f"{state_path}: nothing to resume; train without --resume first")
    state = load_file(state_path, STATE_FORMAT) if resume else None  # checked before the corpus loads
    if resume:
        check_resumable(state, state_path, config)
    processes = start_processes(config.device)
    log = log if processes.main else (lambda *a, **k: None)
    if config.select not in SELECTIONS:
        raise UserError(f"--select must be one of {', '.join(SELECTIONS)}, not {config.select!r}")
    source = CorpusSource.of(corpus)
    corpus_location = source.location(progress=progress and processes.main)
    corpus = source.load(progress=progress and processes.main)
    data = prepare(corpus, config, load_word_vectors(vectors_path) if vectors_path else None)
    if len(data.train) < config.batch_size * processes.world:
        raise UserError(f"only {len(data.train)} training windows for {processes.world} processes x batch "
                        f"{config.batch_size}; use fewer processes, a smaller --batch-size or a larger corpus")
    net_config = NetworkConfig(vocab_size=len(data.vocabulary), embed_dim=data.embeddings.shape[1],
                               hidden=config.hidden, pose_dim=config.n_components, n_seed=config.window.n_seed,
                               n_target=config.window.n_target, dropout=config.dropout)
    torch.manual_seed(config.seed)
    model = Seq2SeqGesture(net_config, data.embeddings).to(processes.device)
    started_from = init_weights(Path(init), model, data, net_config, log) if init is not None and not resume else None
    optimizer = torch.optim.Adam(model.parameters(), lr=config.lr, betas=tuple(config.betas))
    critic = Critic.make(config, data.pca.components.shape[1], processes)
    average = weight_average(model, config)
    kept = model if average is None else average.module  # the weights validated, judged and saved
    done = resume_state(state, state_path, model, optimizer, data.vocabulary, net_config, log,
                        critic, average) if resume else Progress(started_from=started_from)
    if done.epoch >= config.epochs:
        log(f"already trained for {done.epoch} epochs; nothing to do")
    if data.val is None:
        log("the corpus has no validation windows (no val split): the best epoch is chosen by the training loss")
    wrapped = processes.wrap(model)

    judge = make_judge(config, data, corpus, corpus_location) if processes.main else None
    basis = torch.tensor(data.pca.components, dtype=torch.float32, device=processes.device)  # PCA -> joint coordinates
    for epoch in range(done.epoch, config.epochs):
        for group in optimizer.param_groups:
            group["lr"] = epoch_lr(config, epoch)
        if critic is not None:  # the critic's rate follows the same schedule: a critic left at full rate
            for group in critic.optimizer.param_groups:  # overpowers the slowing network (validation FGD rose)
                group["lr"] = config.critic_lr * epoch_lr(config, epoch) / config.lr
        record = train_epoch(wrapped, optimizer, data.train, config, epoch, processes, progress, basis, critic,
                             average)
        if data.val is not None:
            record.update({f"val_{k}": v for k, v in evaluate_loss(kept, data.val, config, processes.device,
                                                                    basis=basis).items()})
        if judge is not None:  # (the main process alone: it alone writes the checkpoint)
            record.update(judge(kept, processes.device,
                                lambda: checkpoint_contents(kept, net_config, data, config, Progress(epoch + 1))))
        done.history.append(record)
        score = record.get(config.select, record.get("val_loss", record["loss"]))
        improved = score < done.best_val
        if improved:
            done.best_val = score
        done.epoch = epoch + 1
        if processes.main:
            save_epoch(out, state_path, model, optimizer, net_config, data, config, done, improved, critic,
                       keep_epochs, average)
        log(epoch_line(record) + ("  * best" if improved else ""))
    if processes.world > 1:
        import torch.distributed as dist

        dist.destroy_process_group()
    best_by = "training loss" if data.val is None else SELECTIONS[config.select]
    return {"history": done.history, "best_val": done.best_val, "best_by": best_by,
            "checkpoint": str(out)}


SELECTIONS = {"val_clip_fgd": "validation FGD (whole clips)", "val_fgd": "validation FGD (windows)",
              "val_loss": "validation loss"}


def make_judge(config: TrainConfig, data: Prepared, corpus, corpus_location):
    """The epoch's judge `config.select` names (`validation.py`), or None (the validation loss)."""
    from model.seq2seq.validation import ValidationClips, ValidationWindows

    if data.val is None or config.select == "val_loss":
        return None
    if config.select == "val_fgd":
        return ValidationWindows(data, config)
    return ValidationClips(corpus_location, corpus)


def check_resumable(state: dict, state_path: Path, config: TrainConfig) -> None:
    """Refuse to resume a run with settings that would change what it has done so far."""
    theirs = state.get("train_config", {})
    chosen_by = theirs.get("select", config.select)
    if chosen_by != config.select:  # its best so far is in another measure
        raise UserError(f"{state_path} chose its best epoch by {chosen_by}; resume with --select {chosen_by}")
    decay = theirs.get("weight_average", 0.0)
    if decay != config.weight_average:  # its averaged weights so far are another average
        raise UserError(f"{state_path} averaged its weights with decay {decay}; resume with --weight-average {decay}")


def weight_average(model: Seq2SeqGesture, config: TrainConfig):
    """With `config.weight_average` > 0, a moving average of the network's weights over the training
    steps (`torch.optim.swa_utils.AveragedModel`, decay per step): the averaged network is the one
    validated, judged and saved, while the optimizer goes on with the network's own. With a critic,
    the weights swing with the critic's game (the validation clips' FGD 1.06-1.42 from epoch to
    epoch in a low-rate fine-tune); their average stayed at 1.01-1.03. From the start of a run, at
    the full rate, it lagged and did not help (the README's measurements)."""
    if config.weight_average <= 0:
        return None
    from torch.optim.swa_utils import AveragedModel, get_ema_multi_avg_fn

    # use_buffers: the batch norm's running statistics are averaged too, over the same steps as the weights
    return AveragedModel(model, multi_avg_fn=get_ema_multi_avg_fn(config.weight_average), use_buffers=True)


def epoch_lr(config: TrainConfig, epoch: int) -> float:
    """The learning rate of an epoch (a function of the epoch alone, so a resumed run keeps it)."""
    if config.lr_schedule == "constant":
        return config.lr
    if config.lr_schedule == "cosine":
        return config.lr * (1 + math.cos(math.pi * epoch / config.epochs)) / 2
    raise UserError(f"--lr-schedule must be constant or cosine, not {config.lr_schedule!r}")


def init_weights(path: Path, model, data: Prepared, net_config: NetworkConfig, log) -> dict:
    """Start from a checkpoint's weights (`--init`): same vocabulary, network size and pose space.
    Returns what the new run records of it (its path, SHA-256 and epoch)."""
    from model.cache import sha256
    from model.seq2seq.checkpoint import pca_from_tensors

    checkpoint = load_file(path)
    same_pca = np.allclose(pca_from_tensors(checkpoint["pca"]).components, data.pca.components, atol=1e-6)
    if checkpoint.get("vocabulary") != data.vocabulary.words or checkpoint.get("network_config") != net_config.to_dict() \
            or not same_pca:
        raise UserError(f"{path} was trained on another corpus, word vectors or network size; "
                        "--init needs a checkpoint of the same --corpus and --vectors")
    model.load_state_dict(checkpoint["state_dict"])
    log(f"starting from the weights of {path} (its epoch {checkpoint.get('epoch')})")
    return {"checkpoint": str(path), "sha256": sha256(path), "epoch": checkpoint.get("epoch")}


def resume_state(state: dict, state_path: Path, model, optimizer, vocabulary: Vocabulary, net_config: NetworkConfig,
                 log, critic: Critic | None = None, average=None) -> Progress:
    """Load the weights, optimizer and progress of an interrupted run (`state`, read from
    `state_path`) into `model` and `optimizer` (and the critic's, when the state has one; a fresh
    critic otherwise; and the weights' moving `average`)."""
    if state.get("vocabulary") != vocabulary.words or state.get("network_config") != net_config.to_dict():
        raise UserError(f"{state_path} was trained on another corpus, word vectors or network size; "
                        "resume with the same --corpus and --vectors, or train afresh")
    model.load_state_dict(state["model"])
    optimizer.load_state_dict(state["optimizer"])
    if critic is not None and "critic" in state:
        critic.module.load_state_dict(state["critic"])
        critic.optimizer.load_state_dict(state["critic_optimizer"])
    elif critic is not None:
        log("the state has no critic (it was trained without --adversarial-weight): a fresh critic starts")
    if average is not None:
        average.load_state_dict(state["average"])
    chosen_by = SELECTIONS.get(state.get("train_config", {}).get("select", "val_loss"), "validation loss")
    log(f"resuming after epoch {state['epoch']} (best {chosen_by} so far {state['best_val']:.5f})")
    return Progress(state["epoch"], state["best_val"], list(state["history"]), state.get("started_from"))


def train_epoch(wrapped, optimizer, data: Batches, config: TrainConfig, epoch: int, processes: Processes,
                progress: bool, basis: torch.Tensor | None = None, critic: Critic | None = None,
                average=None) -> dict:
    """One pass over this process's share of the training windows (updating the weights' moving
    `average` after each step); returns the epoch's mean loss terms."""
    from tqdm import tqdm

    # Seeded per epoch, so a resumed run equals an uninterrupted one (and per process, so DDP
    # ranks draw different dropout masks).
    torch.manual_seed(config.seed * 100_003 + epoch * 101 + processes.rank)
    per_step = config.batch_size * processes.world
    order = np.random.default_rng([config.seed, epoch]).permutation(len(data))
    n_batches = len(order) // per_step
    order = order[: n_batches * per_step].reshape(n_batches, processes.world, config.batch_size)[:, processes.rank]
    n_seed = config.window.n_seed
    model = getattr(wrapped, "module", wrapped)
    wrapped.train()
    sums = dict.fromkeys(LOSS_TERMS + (("adversarial", "critic") if critic else ()), 0.0)
    started = time.perf_counter()
    bar = tqdm(order, desc=f"epoch {epoch + 1}/{config.epochs}", unit="batch", leave=False,
               disable=not (progress and processes.main))
    spread = data.poses.std(dim=(0, 1)).to(processes.device)  # each PCA component's
    for index in bar:
        words, lengths, poses = data.take(torch.from_numpy(index), processes.device)
        words, inputs = augment_batch(words, poses, config, spread)
        predicted, _ = wrapped(words, lengths, inputs)
        loss, parts = gesture_loss(predicted[:, n_seed:], poses[:, n_seed:], config.loss, basis)
        if critic is not None:  # judged in joint coordinates: the true seed, then the generated poses
            from model.seq2seq.adversarial import critic_loss, generator_term

            real = poses @ basis
            fake = torch.cat([poses[:, :n_seed], predicted[:, n_seed:]], dim=1) @ basis
            parts["adversarial"] = generator_term(critic.module, fake)
            loss = loss + config.adversarial_weight * parts["adversarial"]
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        torch.nn.utils.clip_grad_value_(model.parameters(), config.grad_clip)
        optimizer.step()
        if average is not None:
            average.update_parameters(model)
        if critic is not None:  # then the critic's step, on the same windows
            critic.optimizer.zero_grad(set_to_none=True)
            parts["critic"] = critic_loss(critic.net, real, fake)
            parts["critic"].backward()
            critic.optimizer.step()
            parts = {k: v.detach() for k, v in parts.items()}
        sums["loss"] += loss.item()
        for k, v in parts.items():
            sums[k] += v.item()
        bar.set_postfix(loss=f"{loss.item():.4f}", mse=f"{parts['mse'].item():.4f}",
                        cont=f"{parts['continuity'].item():.3f}", var=f"{parts['variance'].item():.3f}",
                        vel=f"{parts['velocity'].item():.4f}")
    seconds = time.perf_counter() - started
    record = {k: v / max(n_batches, 1) for k, v in sums.items()}
    record.update(epoch=epoch + 1, seconds=seconds, samples_per_s=n_batches * per_step / seconds)
    return record


def augment_batch(words: torch.Tensor, poses: torch.Tensor, config: TrainConfig, spread: torch.Tensor):
    """A training batch's inputs: `config.word_dropout` of the words (not the special tokens)
    replaced by <unk>, and noise of `config.seed_noise` times each component's `spread` on the
    seed poses. The targets (the poses after the seed) are left as they are."""
    if config.word_dropout > 0:
        dropped = (torch.rand(words.shape, device=words.device) < config.word_dropout) & (words >= len(SPECIALS))
        words = words.masked_fill(dropped, UNK)
    if config.seed_noise > 0:
        n_seed = config.window.n_seed
        noise = torch.zeros_like(poses)
        noise[:, :n_seed] = torch.randn_like(poses[:, :n_seed]) * spread * config.seed_noise
        poses = poses + noise
    return words, poses


def epoch_line(record: dict) -> str:
    """The log line of one epoch (without validation figures when there is no val split)."""
    validation = f"val {record['val_loss']:.5f} val_mse {record['val_mse']:.5f}  " if "val_loss" in record else ""
    if "val_fgd" in record:
        validation += f"val_fgd {record['val_fgd']:.3f} val_accel/GT {record['val_acceleration_ratio']:.2f}  "
    if "val_clip_fgd" in record:
        semantic = record["val_clip_semantic"]
        validation += (f"clips: fgd {record['val_clip_fgd']:.3f} accel/GT {record['val_clip_acceleration_ratio']:.2f}"
                       + (f" semantic {semantic:.3f}" if semantic is not None else "") + "  ")
    adversarial = f" adv {record['adversarial']:.4f} critic {record['critic']:.4f}" if "critic" in record else ""
    return (f"epoch {record['epoch']:3d}  loss {record['loss']:.5f} (mse {record['mse']:.5f} "
            f"cont {record['continuity']:.4f} var {record['variance']:.4f} vel {record['velocity']:.4f}{adversarial})  "
            f"{validation}"
            f"{record['samples_per_s']:.0f} samples/s")


def save_epoch(out: Path, state_path: Path, model, optimizer, net_config: NetworkConfig, data: Prepared,
               config: TrainConfig, done: Progress, improved: bool, critic: Critic | None = None,
               keep_epochs: bool = False, average=None) -> None:
    """After an epoch: the checkpoint when it improved (and this epoch's own with `keep_epochs`), of
    the averaged weights when there is an `average`; the resumable state always (all atomically)."""
    if improved or keep_epochs:
        contents = checkpoint_contents(model if average is None else average.module, net_config, data, config, done)
    if improved:
        atomic_save(contents, out)
    if keep_epochs:
        atomic_save(contents, epoch_path(out, done.epoch))
    atomic_save({"format": STATE_FORMAT, "version": VERSION, "model": model.state_dict(),
                 "vocabulary": data.vocabulary.words, "network_config": net_config.to_dict(),
                 "optimizer": optimizer.state_dict(), "epoch": done.epoch, "best_val": done.best_val,
                 "history": done.history, "train_config": config.to_dict(), "started_from": done.started_from,
                 **(critic.state() if critic is not None else {}),
                 **({"average": average.state_dict()} if average is not None else {})}, state_path)


def epoch_path(out: Path, epoch: int) -> Path:
    """Where `keep_epochs` puts an epoch's checkpoint: model.pt -> model.epoch07.pt."""
    return out.with_name(f"{out.stem}.epoch{epoch:02d}{out.suffix}")


def checkpoint_contents(model: Seq2SeqGesture, net_config: NetworkConfig, data: Prepared, config: TrainConfig,
                        done: Progress) -> dict:
    """What a checkpoint file holds (`generate.GestureGenerator` reads it): the weights, network
    config, vocabulary, PCA, training settings and history (and the checkpoint it started from)."""
    return {"format": FORMAT, "version": VERSION, "network_config": net_config.to_dict(),
            "state_dict": {k: v.detach().cpu() for k, v in model.state_dict().items()},
            "vocabulary": data.vocabulary.words, "pca": pca_to_tensors(data.pca), "word_vectors": data.vector_source,
            "fps": FPS, "train_config": config.to_dict(), "history": done.history, "epoch": done.epoch,
            "best_val": done.best_val, "started_from": done.started_from}


@torch.no_grad()
def evaluate_loss(model, data: Batches, config: TrainConfig, device, batch_size: int = 256,
                  basis: torch.Tensor | None = None) -> dict:
    """Mean loss terms over a data set, in eval mode."""
    model.eval()
    n_seed = config.window.n_seed
    sums, count = dict.fromkeys(LOSS_TERMS, 0.0), 0
    for start in range(0, len(data), batch_size):
        index = torch.arange(start, min(start + batch_size, len(data)))
        words, lengths, poses = data.take(index, device)
        predicted, _ = model(words, lengths, poses)
        loss, parts = gesture_loss(predicted[:, n_seed:], poses[:, n_seed:], config.loss, basis)
        sums["loss"] += loss.item() * len(index)
        for k, v in parts.items():
            sums[k] += v.item() * len(index)
        count += len(index)
    return {k: v / count for k, v in sums.items()}
