"""How much of people's motion the proposed model's pose space keeps: each joint's mean
acceleration of the default corpus's validation clips after a round trip through the shipped
checkpoint's PCA (the paper's 10 components, its clipping of components 1 and 4), over the same
clips' own. A method that generates in that space cannot move a joint faster than this ratio
says, whatever its training.

    ./dev run python bench/check_pose_space.py
"""

import numpy as np

from core.skeleton import JOINTS
from model.corpus.source import CorpusSource
from model.seq2seq.generate import GestureGenerator


def acceleration(poses: np.ndarray) -> np.ndarray:
    return np.linalg.norm(np.diff(poses, 2, axis=0), axis=-1).mean(axis=0)


def main():
    pca = GestureGenerator().pca
    clips = CorpusSource().load(progress=False).split("val")
    own = np.mean([acceleration(c.motion.poses) for c in clips], axis=0)
    for clipped in (True, False):
        kept = np.mean([acceleration(pca.inverse_transform(pca.transform(c.motion.poses, clip=clipped)))
                        for c in clips], axis=0)
        with np.errstate(divide="ignore", invalid="ignore"):
            ratios = kept / own
        print(f"{len(clips)} validation clips through {pca.components.shape[0]} components"
              f"{' (clipped as the model is trained)' if clipped else ' (unclipped)'}: accel kept / own")
        print("  " + ", ".join(f"{j} {r:.2f}" for j, r in zip(JOINTS, ratios) if np.isfinite(r)))


if __name__ == "__main__":
    main()
