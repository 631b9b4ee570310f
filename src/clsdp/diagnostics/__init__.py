"""Learning diagnostics: open-loop action error on demo episodes (used while training and by `clsdp diagnose`)."""
