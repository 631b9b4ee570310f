"""clsdp: decentralized multi-agent robot manipulation with CLS-DP on ManiSkill3."""

__version__ = "0.1.0"
