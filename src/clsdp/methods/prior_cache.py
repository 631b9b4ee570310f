"""Stage-2 speed-up: the frozen prior's (mu, log sigma) computed once per dataset frame.

CLS-DP's action-expert samples z ~ p(z | o_t, l) from the frozen stage-1 prior at every step.
The prior is deterministic (eval mode, no augmentation) and reads only the current frame and the
episode's instruction, so its output per stored frame never changes during stage 2: running the
MiniLM + ResNet prior once over the dataset, instead of at every optimizer step, gives the same
distribution of z at a fraction of the cost. `PriorCachedDataset` adds PRIOR_MEAN and
PRIOR_LOG_STD to each sample; `CLSDPAgent.sample_latent` then samples from them.

With an image shift (`ActionExpertConfig.latent_image_shift`), the cache holds SHIFTED_VIEWS
randomly shifted copies of every frame (fixed seed) and each sample reads one of them at random.
"""

from __future__ import annotations

import numpy as np
import torch
from torch.utils.data import Dataset
from tqdm.auto import tqdm

from clsdp.constants import PRIOR_LOG_STD, PRIOR_MEAN
from clsdp.models.contextualizer import ContextualizerPrior
from clsdp.models.encoders import random_shift

SHIFTED_VIEWS = 8
"""Shifted copies of each frame cached when the prior's image is shifted in stage 2."""


@torch.no_grad()
def prior_statistics(prior: ContextualizerPrior, dataset: Dataset, batch_size: int = 256, shift: int = 0,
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


class PriorCachedDataset(Dataset):
    """A windowed agent dataset whose samples also carry the prior's statistics of their current frame
    (with `shift` > 0: of one of its SHIFTED_VIEWS shifted copies, drawn per sample)."""

    def __init__(self, base: Dataset, prior: ContextualizerPrior, shift: int = 0, seed: int = 0) -> None:
        self.base = base
        if shift:
            with torch.random.fork_rng():
                torch.manual_seed(seed)
                self.mu, self.log_std = prior_statistics(prior, base, shift=shift, views=SHIFTED_VIEWS)  # (S, V, Z)
        else:
            mu, log_std = prior_statistics(prior, base)
            self.mu, self.log_std = mu[:, 0], log_std[:, 0]  # (S, Z)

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
