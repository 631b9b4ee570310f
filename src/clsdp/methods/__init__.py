"""Methods: one `MethodSpec` per method (`spec.py`), each in its own module, registered in `registry.py`.

Teams (`team.py`) drive a method's deployed policies in an env; `per_agent.py` is the decentralized
action-expert that CLS-DP, "w/o CLS" and the state-only diagnostic share.
"""

from clsdp.methods.registry import (
    DEFAULT_METHOD,
    METHODS,
    STEP_COST_BASELINES,
    MethodName,
    StageName,
    configure,
    get_method,
    method_of,
)
from clsdp.methods.spec import POLICY_STAGE, DeploySettings, MethodSpec, StageModel

__all__ = [
    "DEFAULT_METHOD", "METHODS", "POLICY_STAGE", "STEP_COST_BASELINES", "DeploySettings", "MethodName", "MethodSpec", "StageModel",
    "StageName", "configure", "get_method", "method_of",
]
