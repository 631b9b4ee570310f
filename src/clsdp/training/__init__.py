"""CLS-DP training: one loop for both stages (`loop`), the stages (`stages`), checkpoints with exact
resume (`checkpoint`), EMA (`ema`), data order (`data`), synthetic data (`synthetic`), the
`clsdp train` CLI (`cli`) and benchmarks (`bench`).

Nothing is imported here: `clsdp.config` imports `clsdp.training.config`, and eager re-exports
would make that a circular import.
"""
