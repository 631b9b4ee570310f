"""Stage-2 speed-up: the frozen prior's (mu, log sigma) computed once per dataset frame.

CLS-DP's action-expert samples z ~ p(z | o_t, l) from the frozen stage-1 prior at every step.
The prior is deterministic (eval mode, no augmentation) and reads only the current frame and the
episode's instruction, so its output per stored frame never changes during stage 2: running the
MiniLM + ResNet prior once over the dataset, instead of at every optimizer step, gives the same
distribution of z at a fraction of the cost. `PriorCachedDataset` adds PRIOR_MEAN and
PRIOR_LOG_STD to each sample; `CLSDPAgent.sample_latent` then samples from them.

With an image shift (`ActionExpertConfig.latent_image_shift`), the cache holds SHIFTED_VIEWS
randomly shifted copies of every frame (fixed seed) and each sample reads one of them at random.

Given a `cache_dir` (the stage's run folder), the statistics are also kept on disk as
`prior_cache_<key>.npz` and read back by a resumed training: the key hashes the prior's weights,
the frames the dataset reads (`frames_fingerprint`), the shift, the views, the seed and the batch
size, so that any change computes them again. On a long task the cache costs minutes per run (8
views of every frame), which a resume after a session's end would otherwise pay again.
"""

from __future__ import annotations

import hashlib
import json
import zipfile
from pathlib import Path

import numpy as np
import torch
from torch import nn
from torch.utils.data import Dataset
from tqdm.auto import tqdm

from clsdp.atomic import atomic_output
from clsdp.constants import PRIOR_LOG_STD, PRIOR_MEAN
from clsdp.models.contextualizer import ContextualizerPrior
from clsdp.models.encoders import random_shift

SHIFTED_VIEWS = 8
"""Shifted copies of each frame cached when the prior's image is shifted in stage 2."""
BATCH_SIZE = 256
"""Frames a pass of the prior; with a shift, the random draws depend on it."""
CACHE_SCHEMA = "clsdp.prior_cache/1"


@torch.no_grad()
def prior_statistics(prior: ContextualizerPrior, dataset: Dataset, batch_size: int = BATCH_SIZE, shift: int = 0,
                     views: int = 1, progress: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """(mu, log sigma), each (S, views, Z) float32, of every sample's current frame of a windowed agent
    dataset; with shift > 0 each view is the frame shifted by up to `shift` pixels (random_shift).
    Every frame is read once, whatever the number of views; `progress` shows a bar over the batches."""
    prior.eval()
    device = next(prior.parameters()).device
    mus, log_stds = [], []
    for lo in tqdm(range(0, len(dataset), batch_size), desc="prior cache", leave=False, disable=not progress):
        samples = [dataset.current_frame(i) for i in range(lo, min(lo + batch_size, len(dataset)))]
        images = torch.stack([image for image, _ in samples]).to(device)  # (b, 3, h, w)
        texts = [text for _, text in samples]
        stats = [prior(random_shift(images, shift) if shift else images, texts) for _ in range(views)]
        mus.append(torch.stack([mu for mu, _ in stats], dim=1).cpu().numpy())  # (b, views, Z)
        log_stds.append(torch.stack([log_std for _, log_std in stats], dim=1).cpu().numpy())
    return np.concatenate(mus), np.concatenate(log_stds)


def weights_digest(module: nn.Module) -> str:
    """SHA-256 of a module's state (names, dtypes, shapes and bytes of every tensor)."""
    digest = hashlib.sha256()
    for name, tensor in sorted(module.state_dict().items()):
        flat = tensor.detach().cpu().contiguous().reshape(-1)
        digest.update(f"{name}:{flat.dtype}:{tuple(tensor.shape)}".encode())
        digest.update(flat.view(torch.uint8).numpy().tobytes())
    return digest.hexdigest()


def cache_key(prior: ContextualizerPrior, frames: str, shift: int, views: int, seed: int) -> str:
    """The name of a cache of the prior's statistics: a hash of everything they depend on."""
    parts = {"schema": CACHE_SCHEMA, "prior": weights_digest(prior), "frames": frames, "shift": shift,
             "views": views, "seed": seed, "batch_size": BATCH_SIZE}
    return hashlib.sha256(json.dumps(parts, sort_keys=True).encode()).hexdigest()[:20]


def _compute(prior: ContextualizerPrior, dataset: Dataset, shift: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """(mu, log sigma): (S, V, Z) with a shift, else (S, Z)."""
    if shift:
        with torch.random.fork_rng():
            torch.manual_seed(seed)
            return prior_statistics(prior, dataset, shift=shift, views=SHIFTED_VIEWS)
    mu, log_std = prior_statistics(prior, dataset)
    return mu[:, 0], log_std[:, 0]


def _read(path: Path, samples: int) -> tuple[np.ndarray, np.ndarray] | None:
    """A saved cache of `samples` rows, or None when there is none or it does not read back whole."""
    try:
        with np.load(path) as saved:
            mu, log_std = saved["mu"], saved["log_std"]
    except (OSError, ValueError, KeyError, zipfile.BadZipFile):
        return None
    return (mu, log_std) if len(mu) == len(log_std) == samples else None


def cached_statistics(prior: ContextualizerPrior, dataset: Dataset, shift: int = 0, seed: int = 0,
                      cache_dir: Path | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The prior's statistics of every frame of `dataset`, read from `cache_dir` when a cache with the
    same key is there, else computed (and saved there, atomically, when `cache_dir` is given and the
    dataset names its frames)."""
    frames = getattr(dataset, "frames_fingerprint", None)
    if cache_dir is None or frames is None:
        return _compute(prior, dataset, shift, seed)
    views = SHIFTED_VIEWS if shift else 1
    path = Path(cache_dir) / f"prior_cache_{cache_key(prior, frames(), shift, views, seed)}.npz"
    saved = _read(path, len(dataset))
    if saved is not None:
        return saved
    mu, log_std = _compute(prior, dataset, shift, seed)
    with atomic_output(path) as tmp:
        np.savez(tmp, mu=mu, log_std=log_std)
    return mu, log_std


class PriorCachedDataset(Dataset):
    """A windowed agent dataset whose samples also carry the prior's statistics of their current frame
    (with `shift` > 0: of one of its SHIFTED_VIEWS shifted copies, drawn per sample); with `cache_dir`,
    the statistics are kept there across runs (`cached_statistics`)."""

    def __init__(self, base: Dataset, prior: ContextualizerPrior, shift: int = 0, seed: int = 0,
                 cache_dir: Path | None = None) -> None:
        self.base = base
        self.mu, self.log_std = cached_statistics(prior, base, shift, seed, cache_dir)  # (S, V, Z) or (S, Z)

    def __len__(self) -> int:
        return len(self.base)

    def __getattr__(self, name: str):
        # episodes, steps, ... of the base (diagnostics read them); only called for missing attributes
        if name == "base":
            raise AttributeError(name)
        return getattr(self.base, name)

    def __getitem__(self, index: int) -> dict:
        mu, log_std = self.mu[index], self.log_std[index]
        if mu.ndim == 2:  # shifted views: one at random
            view = int(torch.randint(len(mu), ()))
            mu, log_std = mu[view], log_std[view]
        return {**self.base[index], PRIOR_MEAN: torch.from_numpy(mu), PRIOR_LOG_STD: torch.from_numpy(log_std)}
