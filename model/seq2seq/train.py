"""Training the proposed network (the paper's Section IV-C).

Adam (lr 1e-4 as the paper; the shipped model used 1e-3), batch 64, gradients clipped to (-5, 5);
the loss of `network.gesture_loss` (the paper's terms with the spread matched to the truth's by
default; `PAPER_LOSS` for the paper's own); against memorising, word dropout and noise on the seed
poses (`training_data.py`); a cosine learning-rate schedule; optionally a motion critic's term
(`adversarial.py`, `adversarial_weight`), which makes the network commit where MSE alone averages;
validation loss each epoch, and the epoch kept by the FGD of the whole validation clips generated as
the test's are (`validation.py`; the validation loss prefers damped motion), and every epoch's with
`keep_epochs`; optionally a moving average of the weights over the steps (`weight_average`)
validated and saved in their place; fine-tuning (`init`); resumable; deterministic for a seed on the
CPU; CUDA when present; several GPUs under `torchrun` (DistributedDataParallel, `processes.py`)
with the same command.

The settings are one `TrainConfig`, checked whole (`TrainConfig.check`) before any process group
starts or corpus loads; a run's state (its network, optimizer, critic, average and progress) is one
`Run`, which each step of the loop takes.
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import torch

from core.chunking import FPS
from core.errors import UserError
from model.corpus.windows import WindowConfig
from model.pca import PAPER_CLIP
from model.seq2seq.adversarial import Critic
from model.seq2seq.checkpoint import FORMAT, STATE_FORMAT, VERSION, atomic_save, load_file, pca_to_tensors
from model.seq2seq.network import LOSS_TERMS, LossWeights, NetworkConfig, Seq2SeqGesture, gesture_loss
from model.seq2seq.processes import Processes, start_processes
from model.seq2seq.training_data import Batches, Prepared, augment_batch, prepare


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
    critic_norm: str = "none"  # "spectral": each critic layer's spectral norm held at 1 (Miyato et al. 2018)
    weight_average: float = 0.0  # decay of a moving average of the weights over the steps; 0: none

    def check(self) -> None:
        """Every setting in its range, checked at once, before any process group starts or corpus
        loads; a UserError names the setting (the command line, its flag)."""
        for name in ("epochs", "batch_size"):
            if getattr(self, name) < 1:
                raise UserError(f"{{param}} must be at least 1, not {getattr(self, name)}", param=name)
        if self.window.stride < 1:
            raise UserError(f"{{param}} must be at least 1, not {self.window.stride}", param="stride")
        if not (self.lr > 0 and math.isfinite(self.lr)):
            raise UserError(f"{{param}} must be a positive number, not {self.lr}", param="lr")
        if not 0 <= self.word_dropout < 1:
            raise UserError(f"{{param}} is a share of the words below 1, not {self.word_dropout}", param="word_dropout")
        if not 0 <= self.seed_noise <= 10:
            raise UserError(f"{{param}} is 0 to 10 standard deviations, not {self.seed_noise}", param="seed_noise")
        if not 0 <= self.adversarial_weight < math.inf:
            raise UserError("{param} must be 0 (no critic) or a finite positive number", param="adversarial_weight")
        if not 0 <= self.weight_average < 1:
            raise UserError("{param} is a decay per step from 0 (none) to below 1, such as 0.998",
                            param="weight_average")
        if not (self.critic_lr > 0 and math.isfinite(self.critic_lr)):
            raise UserError(f"{{param}} must be a positive number, not {self.critic_lr}", param="critic_lr")
        choices = {"lr_schedule": ("cosine", "constant"), "select": tuple(SELECTIONS), "device": ("auto", "cpu", "cuda"),
                   "critic_norm": ("none", "spectral")}
        for name, allowed in choices.items():
            if getattr(self, name) not in allowed:
                raise UserError(f"{{param}} must be one of {', '.join(allowed)}, not {getattr(self, name)!r}", param=name)
        if self.device == "cuda" and not torch.cuda.is_available():
            raise UserError("{param} cuda: no CUDA device is available here; use cpu or auto", param="device")

    def to_dict(self) -> dict:
        d = asdict(self)
        d["pca_clip"] = {str(k): list(v) for k, v in self.pca_clip.items()}
        d["betas"] = list(self.betas)
        return d


@dataclass
class Progress:
    """Where a run stands: the epochs done, the best score so far (in `select`'s measure), every epoch's record,
    and the checkpoint it started from (`init`: its path, SHA-256 and epoch), if any."""

    epoch: int = 0
    best_val: float = math.inf
    history: list = field(default_factory=list)
    started_from: dict | None = None


@dataclass
class Run:
    """One training run: its settings, where it writes, the processes, the encoded corpus and
    everything it updates (the network, its optimizer, the critic, the weights' average, the
    progress)."""

    config: TrainConfig
    out: Path
    processes: Processes
    data: Prepared
    net_config: NetworkConfig
    model: Seq2SeqGesture
    optimizer: torch.optim.Optimizer
    critic: Critic | None
    average: torch.nn.Module | None  # torch.optim.swa_utils.AveragedModel
    progress: Progress
    keep_epochs: bool = False

    @property
    def state_path(self) -> Path:
        return state_path_of(self.out)

    @property
    def kept(self) -> Seq2SeqGesture:
        """The weights validated, judged and saved: the moving average's when there is one."""
        return self.model if self.average is None else self.average.module

    @property
    def basis(self) -> torch.Tensor:
        """PCA components -> joint coordinates, on the run's device."""
        return torch.tensor(self.data.pca.components, dtype=torch.float32, device=self.processes.device)


def state_path_of(out: str | Path) -> Path:
    """Where a run writing `out` keeps its resumable state: OUT.state."""
    out = Path(out)
    return out.with_name(out.name + ".state")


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
    state = check_run(config, out, resume, init)  # all of it before the process group and the corpus
    processes = start_processes(config.device)
    log = log if processes.main else (lambda *a, **k: None)
    source = CorpusSource.of(corpus)
    corpus_location = source.location(progress=progress and processes.main)
    corpus = source.load(progress=progress and processes.main)
    data = prepare(corpus, config, load_word_vectors(vectors_path) if vectors_path else None)
    if len(data.train) < config.batch_size * processes.world:
        raise UserError(f"only {len(data.train)} training windows for {processes.world} processes x batch "
                        f"{config.batch_size}; use fewer processes, a smaller {{param}} or a larger corpus",
                        param="batch_size")
    run = start_run(config, out, processes, data, init, state, keep_epochs, log)
    if run.progress.epoch >= config.epochs:
        log(f"already trained for {run.progress.epoch} epochs; nothing to do")
    if data.val is None:
        log("the corpus has no validation windows (no val split): the best epoch is chosen by the training loss")
    judge = make_judge(config, data, corpus, corpus_location) if processes.main else None
    wrapped, basis = processes.wrap(run.model), run.basis
    for epoch in range(run.progress.epoch, config.epochs):
        set_epoch_rates(run, epoch)
        record = train_epoch(run, wrapped, epoch, progress)
        if data.val is not None:
            record.update({f"val_{k}": v for k, v in evaluate_loss(run.kept, data.val, config, processes.device,
                                                                    basis=basis).items()})
        if judge is not None:  # (the main process alone: it alone writes the checkpoint)
            record.update(judge(run.kept, processes.device, lambda: checkpoint_contents(run, Progress(epoch + 1))))
        done = run.progress
        done.history.append(record)
        score = record.get(config.select, record.get("val_loss", record["loss"]))
        improved = score < done.best_val
        if improved:
            done.best_val = score
        done.epoch = epoch + 1
        if processes.main:
            save_epoch(run, improved)
        log(epoch_line(record) + ("  * best" if improved else ""))
    if processes.world > 1:
        import torch.distributed as dist

        dist.destroy_process_group()
    best_by = "training loss" if data.val is None else SELECTIONS[config.select]
    return {"history": run.progress.history, "best_val": run.progress.best_val, "best_by": best_by,
            "checkpoint": str(out)}


def check_run(config: TrainConfig, out: Path, resume: bool, init: str | Path | None) -> dict | None:
    """Everything about a run that can be wrong, said before any work: the settings, a state to
    resume that matches the settings (and, with `init`, started from it), an `init` checkpoint that reads. Returns
    the state to resume (None for a new run)."""
    config.check()
    if init is not None:
        load_file(init)  # a wrong file is said before the corpus loads
    if not resume:
        return None
    state_path = state_path_of(out)
    if not state_path.exists():
        raise UserError(f"{state_path}: nothing to resume; train without resuming first")
    state = load_file(state_path, STATE_FORMAT)
    check_resumable(state, state_path, config)
    if init is not None:
        check_resumed_init(state, state_path, Path(init))
    return state


def check_resumed_init(state: dict, state_path: Path, init: Path) -> None:
    """`--init` with `--resume` (a second stage killed half-way, run again with its command): the
    interrupted run must have started from that very checkpoint (its SHA-256), else one line."""
    from core.cache import sha256

    started = state.get("started_from")
    if started is None:
        raise UserError(f"{state_path} did not start from a checkpoint; resume it without {{param}}", param="init")
    if started["sha256"] != sha256(init):
        raise UserError(f"{state_path} started from {started['checkpoint']} (SHA-256 {started['sha256'][:12]}), not "
                        f"{init}; resume with that {{param}}, or without one", param="init")


def start_run(config: TrainConfig, out: Path, processes: Processes, data: Prepared, init, state: dict | None,
              keep_epochs: bool, log) -> Run:
    """The run's network, optimizer, critic and average: new, from `init`'s weights, or resumed from `state`."""
    net_config = NetworkConfig(vocab_size=len(data.vocabulary), embed_dim=data.embeddings.shape[1],
                               hidden=config.hidden, pose_dim=config.n_components, n_seed=config.window.n_seed,
                               n_target=config.window.n_target, dropout=config.dropout)
    torch.manual_seed(config.seed)
    model = Seq2SeqGesture(net_config, data.embeddings).to(processes.device)
    started_from = init_weights(Path(init), model, data, net_config, log) if init is not None and state is None else None
    optimizer = torch.optim.Adam(model.parameters(), lr=config.lr, betas=tuple(config.betas))
    run = Run(config, out, processes, data, net_config, model, optimizer,
              critic=Critic.make(config, data.pca.components.shape[1], processes),
              average=weight_average(model, config), progress=Progress(started_from=started_from),
              keep_epochs=keep_epochs)
    if state is not None:
        resume_state(run, state, log)
    return run


def set_epoch_rates(run: Run, epoch: int) -> None:
    """The epoch's learning rate for the network, and for the critic the same schedule: a critic
    left at full rate overpowers the slowing network (validation FGD rose)."""
    config = run.config
    for group in run.optimizer.param_groups:
        group["lr"] = epoch_lr(config, epoch)
    if run.critic is not None:
        for group in run.critic.optimizer.param_groups:
            group["lr"] = config.critic_lr * epoch_lr(config, epoch) / config.lr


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
        raise UserError(f"{state_path} chose its best epoch by {chosen_by}; resume with the same {{param}} "
                        f"({chosen_by})", param="select")
    if theirs.get("critic_norm", "none") != config.critic_norm:  # its critic's weights are another layer's
        raise UserError(f"{state_path}'s critic was trained with critic norm {theirs.get('critic_norm', 'none')}; "
                        "resume with the same {param}", param="critic_norm")
    decay = theirs.get("weight_average", 0.0)
    if decay != config.weight_average:  # its averaged weights so far are another average
        raise UserError(f"{state_path} averaged its weights with decay {decay}; resume with the same {{param}} "
                        f"({decay})", param="weight_average")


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
    raise ValueError(f"unknown lr_schedule {config.lr_schedule!r}")  # TrainConfig.check said so first


def init_weights(path: Path, model, data: Prepared, net_config: NetworkConfig, log) -> dict:
    """Start from a checkpoint's weights (`--init`): same vocabulary, network size and pose space.
    Returns what the new run records of it (its path, SHA-256 and epoch)."""
    from core.cache import sha256
    from model.seq2seq.checkpoint import pca_from_tensors

    checkpoint = load_file(path)
    same_pca = np.allclose(pca_from_tensors(checkpoint["pca"]).components, data.pca.components, atol=1e-6)
    if checkpoint.get("vocabulary") != data.vocabulary.words or checkpoint.get("network_config") != net_config.to_dict() \
            or not same_pca:
        raise UserError(f"{path} was trained on another corpus, word vectors or network size; "
                        "{param} needs a checkpoint of the same corpus and word vectors", param="init")
    model.load_state_dict(checkpoint["state_dict"])
    log(f"starting from the weights of {path} (its epoch {checkpoint.get('epoch')})")
    return {"checkpoint": str(path), "sha256": sha256(path), "epoch": checkpoint.get("epoch")}


def resume_state(run: Run, state: dict, log) -> None:
    """Load the weights, optimizer and progress of an interrupted run (`state`, read from its
    OUT.state) into `run` (and the critic's, when the state has one, a fresh critic otherwise; and
    the weights' moving average)."""
    if state.get("vocabulary") != run.data.vocabulary.words or state.get("network_config") != run.net_config.to_dict():
        raise UserError(f"{run.state_path} was trained on another corpus, word vectors or network size; "
                        "resume with the same corpus and word vectors, or train afresh")
    run.model.load_state_dict(state["model"])
    run.optimizer.load_state_dict(state["optimizer"])
    if run.critic is not None and "critic" in state:
        run.critic.module.load_state_dict(state["critic"])
        run.critic.optimizer.load_state_dict(state["critic_optimizer"])
    elif run.critic is not None:
        log("the state has no critic (it was trained without a critic): a fresh critic starts")
    if run.average is not None:
        run.average.load_state_dict(state["average"])
    chosen_by = SELECTIONS.get(state.get("train_config", {}).get("select", "val_loss"), "validation loss")
    log(f"resuming after epoch {state['epoch']} (best {chosen_by} so far {state['best_val']:.5f})")
    run.progress = Progress(state["epoch"], state["best_val"], list(state["history"]), state.get("started_from"))


def train_epoch(run: Run, wrapped: torch.nn.Module, epoch: int, progress: bool = True) -> dict:
    """One pass over this process's share of the training windows (`wrapped`: the run's network,
    wrapped for DistributedDataParallel under torchrun), updating the weights' moving average after
    each step; returns the epoch's mean loss terms."""
    from tqdm import tqdm

    config, processes, data, optimizer = run.config, run.processes, run.data.train, run.optimizer
    critic, average, basis = run.critic, run.average, run.basis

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


def save_epoch(run: Run, improved: bool) -> None:
    """After an epoch: the checkpoint when it improved (and this epoch's own with `keep_epochs`), of
    the averaged weights when there is an average; the resumable state always (all atomically)."""
    if improved or run.keep_epochs:
        contents = checkpoint_contents(run, run.progress)
    if improved:
        atomic_save(contents, run.out)
    if run.keep_epochs:
        atomic_save(contents, epoch_path(run.out, run.progress.epoch))
    done, critic, average = run.progress, run.critic, run.average
    atomic_save({"format": STATE_FORMAT, "version": VERSION, "model": run.model.state_dict(),
                 "vocabulary": run.data.vocabulary.words, "network_config": run.net_config.to_dict(),
                 "optimizer": run.optimizer.state_dict(), "epoch": done.epoch, "best_val": done.best_val,
                 "history": done.history, "train_config": run.config.to_dict(), "started_from": done.started_from,
                 **(critic.state() if critic is not None else {}),
                 **({"average": average.state_dict()} if average is not None else {})}, run.state_path)


def epoch_path(out: Path, epoch: int) -> Path:
    """Where `keep_epochs` puts an epoch's checkpoint: model.pt -> model.epoch07.pt."""
    return out.with_name(f"{out.stem}.epoch{epoch:02d}{out.suffix}")


def checkpoint_contents(run: Run, done: Progress) -> dict:
    """What a checkpoint file holds (`generate.GestureGenerator` reads it): the kept weights, network
    config, vocabulary, PCA, training settings and the history up to `done` (and the checkpoint it
    started from)."""
    data = run.data
    return {"format": FORMAT, "version": VERSION, "network_config": run.net_config.to_dict(),
            "state_dict": {k: v.detach().cpu() for k, v in run.kept.state_dict().items()},
            "vocabulary": data.vocabulary.words, "pca": pca_to_tensors(data.pca), "word_vectors": data.vector_source,
            "fps": FPS, "train_config": run.config.to_dict(), "history": done.history, "epoch": done.epoch,
            "best_val": done.best_val, "started_from": done.started_from or run.progress.started_from}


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
