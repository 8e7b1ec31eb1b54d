"""Cameras written one by one: reruns keep what is complete and valid, a kill leaves nothing half
written, and a local Dask cluster writes the same bytes as one process."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from fvvgraph.detector.pose2d import estimate_capture

pytest.importorskip("onnxruntime")
FRAMES = 4


def _tree(root: Path) -> dict[str, bytes]:
    """Every keypoint file of a capture, by relative path."""
    return {str(p.relative_to(root)): p.read_bytes()
            for p in sorted((root / "keypoints").rglob("*.json"))}


@pytest.fixture(scope="module")
def reference(videos: list[Path], tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The four cameras in one process, batched together (the default)."""
    return estimate_capture(videos, tmp_path_factory.mktemp("ref") / "cap", max_frames=FRAMES)


@pytest.mark.slow
def test_cameras_alone_give_the_batched_bytes(reference: Path, videos: list[Path],
                                              tmp_path: Path) -> None:
    out = estimate_capture(videos, tmp_path / "cap", max_frames=FRAMES, max_batch=1)
    assert _tree(out) == _tree(reference)
    assert len(_tree(out)) == 4 * FRAMES


@pytest.mark.slow
def test_rerun_keeps_complete_cameras_and_redoes_damaged_ones(reference: Path,
                                                               videos: list[Path],
                                                               tmp_path: Path) -> None:
    out = tmp_path / "cap"
    estimate_capture(videos[:2], out, max_frames=FRAMES)
    calls: list[tuple[str, bool]] = []
    estimate_capture(videos[:2], out, max_frames=FRAMES,
                     on_camera=lambda n, e: calls.append((n, e)))
    assert sorted(calls) == [("cam01", False), ("cam02", False)]
    # A damaged file, a missing file: those cameras are estimated again, the others kept.
    victim = sorted((out / "keypoints" / "cam02").iterdir())[1]
    victim.write_text(victim.read_text().replace("1", "2", 1))
    calls.clear()
    estimate_capture(videos[:2], out, max_frames=FRAMES,
                     on_camera=lambda n, e: calls.append((n, e)))
    assert sorted(calls) == [("cam01", False), ("cam02", True)]
    # Other settings are other results: nothing is kept.
    calls.clear()
    estimate_capture(videos[:2], out, max_frames=FRAMES, input_size=(160, 224),
                     on_camera=lambda n, e: calls.append((n, e)))
    assert sorted(calls) == [("cam01", True), ("cam02", True)]
    estimate_capture(videos[:2], out, max_frames=FRAMES)
    ref = {k: v for k, v in _tree(reference).items() if "cam01" in k or "cam02" in k}
    assert _tree(out) == ref


@pytest.mark.slow
def test_killed_run_resumes_without_redoing_finished_cameras(reference: Path,
                                                             videos: list[Path],
                                                             tmp_path: Path) -> None:
    out = tmp_path / "cap"
    cmd = [sys.executable, "-c", "import sys; from fvvgraph.cli import main; "
           "sys.exit(main(sys.argv[1:]))", "pose2d", *map(str, videos), "--out", str(out),
           "--max-frames", str(FRAMES), "--max-batch", "1"]
    log = tmp_path / "stderr.txt"
    with log.open("wb") as err:
        proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=err)
    first = out / "pose2d-cameras" / "cam01.json"
    deadline = time.monotonic() + 300
    try:
        while not first.exists() and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.05)
        assert first.exists(), log.read_text()
        os.kill(proc.pid, signal.SIGKILL)
    finally:
        proc.wait()
    assert proc.returncode == -signal.SIGKILL
    assert not (out / "pose2d.json").exists()  # the run did not finish
    written = {p.name for p in (out / "keypoints").iterdir() if not p.name.startswith(".")}
    assert "cam01" in written and written != {"cam01", "cam02", "cam03", "cam04"}
    for name in written:  # a camera folder in place is whole
        assert len(list((out / "keypoints" / name).iterdir())) == FRAMES
    stamp = {p.name: p.stat().st_mtime_ns for p in (out / "keypoints" / "cam01").iterdir()}
    calls: list[tuple[str, bool]] = []
    estimate_capture(videos, out, max_frames=FRAMES, max_batch=1,
                     on_camera=lambda n, e: calls.append((n, e)))
    assert ("cam01", False) in calls and ("cam04", True) in calls
    assert {p.name: p.stat().st_mtime_ns for p in (out / "keypoints" / "cam01").iterdir()} == stamp
    assert not [p for p in (out / "keypoints").iterdir() if p.name.startswith(".")]
    assert _tree(out) == _tree(reference)


@pytest.mark.slow
def test_local_dask_cluster_writes_the_same_bytes(reference: Path, videos: list[Path],
                                                  tmp_path: Path) -> None:
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  protocol="tcp", host="127.0.0.1", scheduler_port=0,
                                  dashboard_address=None, worker_dashboard_address=None,
                                  silence_logs=40) as cluster:
        calls: list[tuple[str, bool]] = []
        out = estimate_capture(videos, tmp_path / "cap", max_frames=FRAMES, threads=1,
                               scheduler=cluster.scheduler_address,
                               on_camera=lambda n, e: calls.append((n, e)))
    assert sorted(calls) == [(f"cam0{c}", True) for c in range(1, 5)]
    assert _tree(out) == _tree(reference)


def test_unreachable_scheduler_is_an_input_error(videos: list[Path], tmp_path: Path) -> None:
    pytest.importorskip("distributed")
    from fvvgraph.errors import InputError

    with pytest.raises(InputError, match=r"scheduler 'tcp://127\.0\.0\.1:9': cannot connect"):
        estimate_capture(videos[:1], tmp_path / "cap", max_frames=1,
                         scheduler="tcp://127.0.0.1:9")
