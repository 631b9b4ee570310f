"""`clsdp bench demos`: demos per minute (rendering + recording) with 1 and with 2 workers.

Both runs generate the same seeds of one task into temporary folders, one after the other in
one invocation; the time includes starting the worker processes (about 7 s of shader
compilation each), as a real `clsdp demos` run pays it.
"""

from __future__ import annotations

import dataclasses
import tempfile
import time
from pathlib import Path

from clsdp.experts.demos import DemoConfig, generate_demos


@dataclasses.dataclass
class DemosBenchArgs:
    task: str = "LiftBarrier"
    num: int = 8
    """Demos per run."""
    workers: tuple[int, ...] = (1, 2)
    camera_height: int = 240
    camera_width: int = 320
    json: bool = False


def bench_demos(args: DemosBenchArgs) -> dict:
    """{task, num, camera_hw, demos_per_minute: {workers: rate}}."""
    rates = {}
    for workers in args.workers:
        with tempfile.TemporaryDirectory() as tmp:
            config = DemoConfig(task=args.task, num=args.num, out=Path(tmp), workers=workers,
                                camera_height=args.camera_height, camera_width=args.camera_width)
            start = time.perf_counter()
            generate_demos(config)
            rates[workers] = 60 * args.num / (time.perf_counter() - start)
    return {"task": args.task, "num": args.num, "camera_hw": [args.camera_height, args.camera_width], "demos_per_minute": rates}
