"""The package's shape: layers point one way, each method has one home, every command resolves, ruff is clean."""

from __future__ import annotations

import ast
import importlib
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from clsdp.cli import COMMANDS
from clsdp.methods import METHODS

SRC = Path(__file__).resolve().parents[1] / "src" / "clsdp"
LAYERS: tuple[tuple[str, ...], ...] = (
    ("constants", "atomic", "locks", "seeds", "provenance", "workers"),
    ("config", "normalizer", "geometry"),
    ("data", "envs"),
    ("models", "experts"),
    ("methods",),
    ("runs",),
    ("diagnostics",),
    ("training",),
    ("evaluation",),
    ("speed", "benchmark", "quickstart", "info", "analysis", "api"),
    ("commands", "cli"),
)
"""docs/architecture.md's layers, bottom first: a module may import its own package and lower layers only."""
PROGRAM = "clsdp"
LAYER_OF = {unit: level for level, units in enumerate(LAYERS) for unit in units}


def _unit(module: str) -> str:
    """clsdp.<unit>[.x.y] -> <unit> (a sub-package, or a top-level module)."""
    return module.split(".")[1]


def _imports() -> list[tuple[Path, str, str]]:
    """(file, importing unit, imported unit) for every clsdp import, function-local ones included."""
    edges = []
    for path in SRC.rglob("*.py"):
        parts = path.relative_to(SRC).with_suffix("").parts
        unit = parts[0]
        for node in ast.walk(ast.parse(path.read_text())):
            names = [node.module] if isinstance(node, ast.ImportFrom) and node.module and node.level == 0 else \
                [a.name for a in node.names] if isinstance(node, ast.Import) else []
            edges += [(path, unit, _unit(n)) for n in names if n.startswith("clsdp.")]
    return edges


def test_every_source_unit_has_a_layer() -> None:
    units = {p.relative_to(SRC).with_suffix("").parts[0] for p in SRC.rglob("*.py")} - {"__init__", "__main__"}
    assert units <= set(LAYER_OF), f"add {sorted(units - set(LAYER_OF))} to LAYERS (and docs/architecture.md)"


def test_imports_point_down_the_layers() -> None:
    wrong = [f"{path.relative_to(SRC)}: {a} -> {b}" for path, a, b in _imports()
             if a != b and LAYER_OF[b] >= LAYER_OF[a]]
    assert not wrong, "imports that point up or sideways:\n" + "\n".join(sorted(set(wrong)))


def test_the_named_rules_of_the_issue() -> None:
    edges = {(a, b) for _, a, b in _imports()}
    assert ("evaluation", "training") not in edges and ("models", "data") not in edges
    assert not {b for a, b in edges if a == "models"} & {"envs", "data", "training", "evaluation", "methods", "runs"}


def _string_literals(path: Path) -> set[str]:
    return {n.value for n in ast.walk(ast.parse(path.read_text())) if isinstance(n, ast.Constant) and isinstance(n.value, str)}


@pytest.mark.parametrize("name", list(METHODS))
def test_a_method_name_lives_in_its_own_module_only(name: str) -> None:
    """No module besides the method's own (and the registry) spells a method's name."""
    home = Path(sys.modules[type(METHODS[name]).__module__].__file__)
    allowed = {home, SRC / "methods" / "registry.py"}
    if name == PROGRAM:  # CLS-DP's method name is also the program's, which provenance.py spells
        allowed.add(SRC / "provenance.py")
    found = [p.relative_to(SRC) for p in SRC.rglob("*.py") if p not in allowed and name in _string_literals(p)]
    assert not found, f"method name {name!r} appears in {found}"


def test_no_module_branches_on_a_method_name() -> None:
    pattern = re.compile(r"method\s*(==|!=|in)\s*[\"'(]")
    found = [f"{p.relative_to(SRC)}:{i}" for p in SRC.rglob("*.py")
             for i, line in enumerate(p.read_text().splitlines(), 1) if pattern.search(line)]
    assert not found, found


@pytest.mark.parametrize("name", list(COMMANDS))
def test_every_command_resolves_to_a_function(name: str) -> None:
    module, function = COMMANDS[name].target.split(":")
    assert callable(getattr(importlib.import_module(module), function))
    assert module.endswith("commands"), "commands live in a package's commands.py"


def test_no_library_module_has_a_run_argv_entry_point() -> None:
    found = [p.relative_to(SRC) for p in SRC.rglob("*.py") if p.name not in ("commands.py", "cli.py")
             and re.search(r"^def \w+\(argv: list\[str\]\)", p.read_text(), re.M)]
    assert not found, found


def test_ruff_is_clean() -> None:
    ruff = shutil.which("ruff", path=str(Path(sys.executable).parent)) or shutil.which("ruff")
    assert ruff, "ruff is a test dependency (pip install -e '.[test]' or scripts/setup.sh)"
    root = SRC.parents[1]
    result = subprocess.run([ruff, "check", "src", "tests"], cwd=root, capture_output=True, text=True)
    assert result.returncode == 0, result.stdout + result.stderr


def test_the_entry_point_lists_groups_and_refuses_unknown_commands(capsys: pytest.CaptureFixture[str]) -> None:
    from clsdp.cli import main, resolve

    assert resolve(["bench", "latency", "--json"]) == ("bench latency", ["--json"])
    assert resolve(["demos", "--num", "2"]) == ("demos", ["--num", "2"])
    main(["bench"])
    listing = capsys.readouterr().out
    assert all(f"bench {name}" in listing for name in ("env", "train", "latency", "demos"))
    with pytest.raises(SystemExit, match="unknown sub-command 'bogus'"):
        main(["bench", "bogus"])
    with pytest.raises(SystemExit, match="unknown command 'bogus'"):
        main(["bogus"])
