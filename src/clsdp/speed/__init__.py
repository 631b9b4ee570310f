"""Benchmarks behind `clsdp bench <name>` (`commands.py`): env stepping, training throughput,
inference latency against team size, demo generation. Each prints a table and, with --json, JSON."""
