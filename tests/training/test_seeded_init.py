"""A training follows from its seed: the same seed gives the same weights, another seed other ones."""

from pathlib import Path

import torch
from safetensors.torch import load_file

from clsdp.training.train import TrainJob, run_training


def _weights(out: Path, seed: int, agent: str = "0") -> dict[str, torch.Tensor]:
    run_training(TrainJob(stage="contextualizer", out=out, synthetic=True, synthetic_samples=8, agent=agent,
                          batch_size=4, steps=2, warmup_steps=1, log_every=1, checkpoint_every=2, seed=seed))
    return load_file(out / f"agent{agent}" / "contextualizer" / "checkpoints" / "step_00000002" / "model.safetensors")


def test_same_seed_same_weights_other_seed_other_weights(tmp_path: Path) -> None:
    torch.manual_seed(123)  # whatever the process did before must not matter
    first = _weights(tmp_path / "a", seed=0)
    torch.rand(5)
    again = _weights(tmp_path / "b", seed=0)
    other = _weights(tmp_path / "c", seed=1)
    assert first.keys() == again.keys()
    assert all(torch.equal(first[k], again[k]) for k in first)
    assert not all(torch.equal(first[k], other[k]) for k in first)
    agent1 = _weights(tmp_path / "d", seed=0, agent="1")  # each agent of a team draws its own initial weights
    trained = [k for k in first if "text_encoder" not in k]
    assert not all(torch.equal(first[k], agent1[k]) for k in trained)
