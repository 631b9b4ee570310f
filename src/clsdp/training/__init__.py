"""Training: one loop for every stage of every method (`loop`), a method's stage built through its
spec (`stages`), the training job behind `clsdp train` (`train`), checkpoint writing with exact
resume (`checkpoint`), EMA (`ema`), data and batch order (`data`), synthetic data (`synthetic`)
and the validation measurements (`validation`)."""
