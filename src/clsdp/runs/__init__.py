"""Trained runs on disk, below both training and evaluation: the run-folder layout (`layout`),
reading checkpoints (`checkpoints`), loading a deployed team (`team`) and exporting it (`export`)."""
