"""The machine a benchmark run records: its CPU model from /proc/cpuinfo (or platform's name) and a
fixed single-thread reference workload's seconds."""

from __future__ import annotations

import os
import re
from pathlib import Path

import torch

from clsdp.benchmark.machine import describe_machine, reference_seconds
from clsdp.provenance import cpu_model


def test_cpu_model_reads_the_model_name(tmp_path: Path) -> None:
    cpuinfo = tmp_path / "cpuinfo"
    cpuinfo.write_text("processor\t: 0\nvendor_id\t: AuthenticAMD\nmodel name\t: AMD EPYC 7B13\nflags\t: fpu\n")
    assert cpu_model(cpuinfo) == "AMD EPYC 7B13"


def test_cpu_model_falls_back_without_cpuinfo(tmp_path: Path) -> None:
    blank = tmp_path / "blank"
    blank.write_text("processor\t: 0\nmodel name\t:\n")
    fallback = cpu_model(tmp_path / "missing")
    assert fallback and fallback == cpu_model(blank)


def test_reference_runs_on_one_thread_and_restores_the_count() -> None:
    before = torch.get_num_threads()
    seconds = reference_seconds(iterations=2, repeats=2)
    assert 0 < seconds < 10
    assert torch.get_num_threads() == before


def test_describe_machine_names_cpu_count_and_reference() -> None:
    text = describe_machine()
    assert text.startswith(f"{cpu_model()}, {os.cpu_count()} CPUs, reference ")
    assert re.fullmatch(r".+, \d+ CPUs, reference \d+\.\d{3}s", text)
