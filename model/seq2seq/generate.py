"""Gestures for any text with a trained network: chunking, seeding, crossfading (Algorithm 1).

The words are cut into chunks, one inference each. Chunk k covers output frames
[k m, k m + n + m) at 12 fps and gets the words spoken in that time: by their timings when the
transcript has them (gestures stay with their words: the paper's participants found gestures
running ahead of speech), otherwise by spreading the words evenly over the duration, which gives
the paper's s = S (m + n) frame_duration / speech_duration words per chunk. Each chunk is seeded
with the previous chunk's last n poses (the mean pose for the first) and its m new poses follow
them: the chunks' outputs are concatenated, as the paper's Algorithm 1 does. (A crossfade over the
seed's n frames, which this module did before, blended the previous chunk's poses with the
network's outputs for the seed steps, which training never judges: on the validation clips the
shipped model's FGD was 2.06 with it and 1.13 without, accel/GT 0.85 and 1.03.)
"""

from __future__ import annotations

from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from core.chunking import FPS, plan_chunks
from core.errors import UserError
from core.types import Motion, Transcript

DEFAULT_CHECKPOINT = Path(__file__).parent / "default_checkpoint.pt"
# raised whenever a checkpoint's poses for a sentence change with this code (2: one torch thread);
# part of every key of what generated poses shape (stimulus sets, the demo's evaluation)
GENERATION_VERSION = 2


@dataclass
class Chunk:
    words: list[str]
    word_index: list[int]  # positions of `words` in the transcript
    start_frame: int  # first output frame the chunk covers
    attention: np.ndarray  # (n + m - 1, len(words) + 2): decoder steps x [SOS] words [EOS]


@dataclass
class Generation:
    motion: Motion
    chunks: list[Chunk]
    words: list[str]  # the transcript's tokens
    n_seed: int = 10  # the network's n: frames [start, start + n) of a chunk after the first are its seed

    def attention_matrix(self) -> np.ndarray:
        """All chunks' attention as one (words, frames) matrix: each frame has the weights of the
        chunk that made it (a chunk's seed frames were made by the chunk before). Frame 0 has none."""
        matrix = np.zeros((len(self.words), len(self.motion)))
        for k, chunk in enumerate(self.chunks):
            frames = chunk.start_frame + 1 + np.arange(len(chunk.attention))
            keep = (frames < len(self.motion)) & ((frames >= chunk.start_frame + self.n_seed) if k else True)
            matrix[:, frames[keep]] = 0.0
            for i, row in enumerate(chunk.word_index):
                matrix[row, frames[keep]] = chunk.attention[keep, i + 1]
        return matrix


class GestureGenerator:
    """Load a checkpoint once, then `generate(transcript, duration) -> Motion` for any text.

    >>> generator = GestureGenerator()  # the default checkpoint shipped with the toolkit
    >>> motion = generator.generate(Transcript.from_text("we can hold the whole world"), duration=3.0)
    >>> motion.poses.shape
    (36, 8, 2)
    """

    def __init__(self, checkpoint: str | Path | None = None, engine: str = "fast", loaded: dict | None = None):
        """`loaded`: the checkpoint's contents when they are already in memory (training judges each
        epoch's network this way); `checkpoint` then only names it."""
        import torch

        from model.seq2seq.checkpoint import load_file, pca_from_tensors
        from model.seq2seq.fast_decoder import FastDecoder
        from model.seq2seq.fast_encoder import FastEncoder
        from model.seq2seq.network import NetworkConfig, Seq2SeqGesture
        from model.seq2seq.vocabulary import Vocabulary

        if engine not in ("fast", "torch"):
            raise ValueError("engine must be 'fast' or 'torch'")
        path = Path(checkpoint) if checkpoint is not None else DEFAULT_CHECKPOINT
        data = load_file(path) if loaded is None else loaded
        self.path = path
        missing = [k for k in ("network_config", "state_dict", "pca", "vocabulary") if k not in data]
        if missing:
            raise UserError(f"{path}: a checkpoint without its {', '.join(missing)} (one holds network_config, "
                            "state_dict, pca and vocabulary); retrain it")
        try:
            self.config = NetworkConfig(**data["network_config"])
            self.model = Seq2SeqGesture(self.config)
            self.model.load_state_dict(data["state_dict"])
            self.pca = pca_from_tensors(data["pca"])
            self.vocabulary = Vocabulary(data["vocabulary"])
        except (KeyError, TypeError, ValueError, RuntimeError, AttributeError) as err:
            raise UserError(f"{path}: its parts do not fit together ({_reason(err)}); retrain it") from err
        trained_fps = float(data.get("fps", FPS))  # files from before the rate was stored are 12 fps
        if trained_fps != FPS:
            raise UserError(f"{path}: trained on poses at {trained_fps:g} fps; this toolkit generates at {FPS:g} fps "
                            "(Algorithm 1's chunks): retrain it")
        self.model.eval()
        self.info = {k: data.get(k) for k in ("word_vectors", "epoch", "best_val", "train_config")}
        self.engine = engine
        fast = engine == "fast"
        self.fast_encoder = FastEncoder(self.model) if fast else None
        self.fast_decoder = FastDecoder(self.model) if fast else None
        self._torch = torch

    def generate(self, transcript: Transcript | str, duration: float | None = None) -> Motion:
        return self.generate_detailed(transcript, duration).motion

    def generate_detailed(self, transcript: Transcript | str, duration: float | None = None) -> Generation:
        """Poses (T, 8, 2) at 12 fps with T = round(duration * 12), plus each chunk's attention."""
        c = self.config
        n, m = c.n_seed, c.n_target
        transcript, n_frames, chunk_index = plan_chunks(transcript, duration, n, m)
        tokens = transcript.tokens()
        chunk_words = [[tokens[i] for i in index] for index in chunk_index]

        with self._one_thread():
            outputs, hidden, lengths = self._encode(chunk_words)
            zs = np.zeros((n, c.pose_dim), np.float32)  # the mean pose in PCA space
            running = None
            chunks = []
            for k, (poses, attention) in enumerate(self._decode(outputs, hidden, lengths, zs)):
                running = poses if running is None else np.concatenate([running, poses[n:]])
                chunks.append(Chunk(chunk_words[k], chunk_index[k], k * m, attention))
        running = running[:n_frames].copy()  # (the decoder reuses its buffers)
        if len(running) > 1:
            # frame 0 is the seed made up for the first chunk (the mean pose), not a prediction: the
            # motion starts at the network's own first pose rather than snapping from the mean to it
            running[0] = running[1]
        poses = self.pca.inverse_transform(running)
        return Generation(Motion(poses, FPS, {"method": "proposed", "checkpoint": str(self.path)}), chunks, tokens, n)

    @contextmanager
    def _one_thread(self):
        """Torch on one thread while it generates: a product split over threads is summed in
        another order, so the poses would differ (by about 1e-6) with the machine's core count,
        and a stimulus set built on a 16-core machine or a cluster's worker would not be the
        one built on a laptop. One sentence's matrices are too small to gain from threads."""
        torch = self._torch
        threads = torch.get_num_threads()
        torch.set_num_threads(1)
        try:
            yield
        finally:
            torch.set_num_threads(threads)

    def _encode(self, chunk_words):
        torch = self._torch
        ids, lengths = self.vocabulary.batch(chunk_words)
        if self.engine == "fast":
            return (*self.fast_encoder.encode(ids, lengths), lengths)
        with torch.inference_mode():
            out, hidden = self.model.encode(torch.from_numpy(ids), torch.from_numpy(lengths))
        return out.numpy(), hidden.numpy(), lengths

    def _decode(self, outputs, hidden, lengths, seed):
        """Raw poses and attention of every chunk, chunk k seeded with chunk k - 1's last n poses."""
        if self.engine == "fast":
            return self.fast_decoder.decode_chunks(outputs, hidden, lengths, seed)
        torch = self._torch
        n, steps = len(seed), self.config.n_seed + self.config.n_target
        results = []
        for k, length in enumerate(lengths):
            with torch.inference_mode():
                poses = torch.zeros(1, steps, seed.shape[1])
                poses[0, :n] = torch.from_numpy(seed)
                result, attention = self.model.decode(torch.from_numpy(outputs[k, :length])[None],
                                                      torch.from_numpy(hidden[:, k])[:, None],
                                                      torch.tensor([int(length)]), poses)
            results.append((result[0].numpy(), attention[0].numpy()))
            seed = results[-1][0][-n:]
        return results


def _reason(err: Exception, limit: int = 200) -> str:
    """An exception's message on one line, cut at a word within `limit` characters."""
    if isinstance(err, KeyError):
        return f"no entry {err.args[0]!r}"
    text = " ".join(line.strip() for line in str(err).splitlines() if line.strip()) or type(err).__name__
    return text if len(text) <= limit else text[: text.rfind(" ", 0, limit)] + " ..."
