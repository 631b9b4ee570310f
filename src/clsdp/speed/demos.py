"""`clsdp bench demos`: demos per minute (rendering + recording) with 1 and with 2 workers, with and
without the global head camera.

Every setup generates the same seeds of one task into a temporary folder, one after the other in
one invocation; the time includes starting the worker processes (about 7 s of shader
compilation each), as a real `clsdp demos` run pays it.
"""

from __future__ import annotations

import dataclasses
import itertools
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
    global_camera: tuple[bool, ...] = (False,)
    """Record the global head camera too (`clsdp demos --global-camera`); give both to compare."""
    camera_height: int = 240
    camera_width: int = 320
    out: Path | None = None
    """Also write the JSON here (atomically)."""
    json: bool = False


def bench_demos(args: DemosBenchArgs) -> dict:
    """{task, num, camera_hw, runs: [{workers, global_camera, demos_per_minute}]}."""
    runs = []
    for workers, global_camera in itertools.product(args.workers, args.global_camera):
        with tempfile.TemporaryDirectory() as tmp:
            config = DemoConfig(task=args.task, num=args.num, out=Path(tmp), workers=workers,
                                camera_height=args.camera_height, camera_width=args.camera_width,
                                global_camera=global_camera)
            start = time.perf_counter()
            generate_demos(config)
            runs.append({"workers": workers, "global_camera": global_camera,
                         "demos_per_minute": 60 * args.num / (time.perf_counter() - start)})
    return {"task": args.task, "num": args.num, "camera_hw": [args.camera_height, args.camera_width], "runs": runs}
