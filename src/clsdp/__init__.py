"""clsdp: decentralized multi-agent robot manipulation with CLS-DP on ManiSkill3.

The Python API (`clsdp.api`, docs/usage/python.md) is re-exported here and imported on first use,
so that `import clsdp` (and with it the CLI) stays light:

    from clsdp import eval_seeds, evaluate, load_team, make_env, train
"""

from __future__ import annotations

from typing import Any

__version__ = "0.1.0"

__all__ = ["DeployedTeam", "__version__", "eval_seeds", "evaluate", "load_team", "make_env", "train"]
_API = frozenset(__all__) - {"__version__"}


def __getattr__(name: str) -> Any:
    """`clsdp.<name>` for a name of the API: imports `clsdp.api` (torch, ManiSkill) on first use."""
    if name in _API:
        from clsdp import api

        return getattr(api, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted({*globals(), *_API})
