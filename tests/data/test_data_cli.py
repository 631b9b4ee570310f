"""`clsdp data build` through the real entry point: success, and one clean error line on bad input."""

from __future__ import annotations

from pathlib import Path

import pytest

from clsdp.cli import main
from clsdp.data.store import DatasetStore


def test_build_command_writes_the_dataset(tmp_path: Path, demo_h5: Path) -> None:
    out = tmp_path / "d.zarr"
    main(
        ["data", "build", "--demos", str(demo_h5.parent), "--out", str(out), "--image-size", "8", "--val-ratio", "0.5"]
    )
    store = DatasetStore.open(out)
    assert store.meta.image_size == 8 and store.is_val.sum() == 1


def test_bad_demo_prints_one_error_and_exits_non_zero(
    tmp_path: Path, bad_demo: tuple[Path, str], capsys: pytest.CaptureFixture[str]
) -> None:
    h5, fragment = bad_demo
    with pytest.raises(SystemExit) as caught:
        main(["data", "build", "--demos", str(h5), "--out", str(tmp_path / "d.zarr")])
    assert caught.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith("clsdp data build: error: ") and str(h5) in err and fragment in err
    assert "Traceback" not in err
    assert not (tmp_path / "d.zarr").exists()
