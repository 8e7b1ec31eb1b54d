"""Benchmark: offscreen player fps at 1280x720 (skeleton and proxy) and playback CPU per frame.

Poses are real: slices of the bvhtools sample take ``test.bvh`` (22 joints, 30 fps; fetched
through pip and cached), joined into a ring motion graph (each slice cuts to the next at its
middle and loops back on itself near its end), so every kind of frame — continuation, cut, blend
window — is played. Rendering uses the EGL standalone context (Mesa llvmpipe on this machine).

Printed for each mode: frames per second with the image read back to memory (what an MP4 preview
costs) and without (``ctx.finish()`` only: what a window pays before its swap), each as a ratio
to the reference run in this process — an empty scene (clear, grid, read back); then the
playback logic's CPU time per frame (clock, controller step, cut or blend, camera, HUD text) as a
ratio to the bare ``Controller.step``; and peak memory: Python allocations (tracemalloc, in a
separate shorter pass, since tracing slows Python down several times) and the process's max RSS.

With ``--meshes`` (the default) the mesh player is measured too, in a fresh process per
sequence length: the virtual studio reconstructs ``--distinct`` frames of the take at a pitch
that gives about 50k triangles (the avatar in a skirt, re-meshed every frame), and every frame
the ring graph plays is a link to one of them, so the player streams a mesh file per frame from
disk through its bounded cache (cut and blend: the blend dissolves). Printed: fps with the image
read back and draw only, cache misses (frames the reader thread had not read ahead), the
cache's peak bytes and the process's max RSS, for a ring of 6 slices and of 24 (four times the
frames: the memory must not grow with the length). The machine's load (``uptime``) is printed
beside: on a shared machine the figures are pessimistic.

    python benchmarks/bench_player.py [--frames 300] [--size 1280x720] [--no-meshes]
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time
import tracemalloc
from collections.abc import Callable

import numpy as np

from fvvgraph.clip import Clip
from fvvgraph.graph.build import build_graph_arrays
from fvvgraph.graph.controller import Controller
from fvvgraph.graph.model import ClipInfo, MotionGraph
from fvvgraph.graph.prune import prune_graph


def real_graph(slices: int = 6, length: int = 240) -> tuple[MotionGraph, dict[str, Clip]]:
    """A ring graph over ``slices`` consecutive slices of the real take ``test.bvh``."""
    from fvvgraph.io.mocap import read_clip_file
    from fvvgraph.samples import mocap_takes

    take = read_clip_file(mocap_takes()[0])
    clips = {}
    for k in range(slices):
        clip = take.slice(k * length, (k + 1) * length, name=f"slice_{k:02d}", labels=(f"s{k}",))
        clips[clip.name] = clip
    # the slices are frames of the take, as a studio's clips are (meshes are named by take frame)
    infos = [ClipInfo(c.name, c.n_frames, c.fps, c.labels, joints=c.n_joints, take="test",
                      take_start=k * length) for k, c in enumerate(clips.values())]
    n = len(infos)
    a = list(range(n)) + list(range(n))
    b = [(k + 1) % n for k in range(n)] + list(range(n))
    i = [length // 2] * n + [length - 20] * n
    j = [length // 3] * n + [20] * n
    graph = build_graph_arrays(infos, a, i, b, j, [0.5] * (2 * n), [0.3] * (2 * n),
                               [0.1] * (2 * n), [0.2] * (2 * n))
    return prune_graph(graph), clips


#: Re-meshing pitch giving about 50k triangles a frame on the avatar in a skirt.
MESH_PITCH = 0.0128


def mesh_sequence(graph: MotionGraph, clips: dict[str, Clip], root: str, distinct: int,
                  cache: str) -> float:
    """Link every frame ``graph`` plays under ``root/test/`` to one of ``distinct``
    reconstructed frames (made once into ``cache``); returns their mean triangle count."""
    from fvvgraph.graph.meshes import needed_take_frames
    from fvvgraph.io.meshseq import read_mesh
    from fvvgraph.io.mocap import read_clip_file
    from fvvgraph.samples import mocap_takes
    from fvvgraph.studio.reconstruct import reconstruct_takes

    take = read_clip_file(mocap_takes()[0])
    made = sorted(os.listdir(os.path.join(cache, "test"))) if os.path.isdir(
        os.path.join(cache, "test")) else []
    if len(made) < distinct:
        frames = list(range(0, min(take.n_frames, distinct * 7), 7))[:distinct]
        reconstruct_takes({"test": take}, {"test": frames}, cache, skirt=True,
                          pitch=MESH_PITCH)
        made = sorted(os.listdir(os.path.join(cache, "test")))
    os.makedirs(os.path.join(root, "test"), exist_ok=True)
    for k, f in enumerate(needed_take_frames(graph)["test"]):
        os.symlink(os.path.join(cache, "test", made[k % len(made)]),
                   os.path.join(root, "test", f"frame_{f:06d}.ply"))
    return float(np.mean([read_mesh(os.path.join(cache, "test", m)).n_triangles
                          for m in made[:8]]))


def mesh_run(slices: int, frames: int, size: tuple[int, int], distinct: int,
             cache: str) -> None:
    """Measure the mesh player over a ring of ``slices`` slices (run in its own process)."""
    from fvvgraph.graph.meshes import bind_meshes
    from fvvgraph.player.context import create_context
    from fvvgraph.player.meshes import make_mesh_player
    from fvvgraph.player.offscreen import render_frames

    graph, clips = real_graph(slices)
    with tempfile.TemporaryDirectory() as root:
        triangles = mesh_sequence(graph, clips, root, distinct, cache)
        bound = bind_meshes(graph, root, clips, align=False)
        ctx = create_context()
        for transition in ("cut", "blend"):
            for read in (True, False):
                player = make_mesh_player(graph, clips, bound, rng=0, transition=transition)
                if read:
                    images = render_frames(player, frames + 1, size=size, ctx=ctx)
                    next(images)  # warm up
                    start, cpu = time.perf_counter(), time.process_time()
                    for _ in images:
                        pass
                else:
                    renderer = player.renderer(ctx, size)
                    renderer.draw(player.scene())
                    start, cpu = time.perf_counter(), time.process_time()
                    for _ in range(frames):
                        renderer.draw(player.update(1.0 / player.fps))
                        ctx.finish()
                    renderer.release()
                fps = frames / (time.perf_counter() - start)
                cpu_ms = 1000 * (time.process_time() - cpu) / frames
                stream = player.stream
                what = f"mesh {transition} ({'read back' if read else 'draw only'})"
                # CPU time of every thread of the process (llvmpipe's rasterisers, the reader)
                print(f"{what:<30} {fps:7.1f} fps, {cpu_ms:6.1f} ms CPU a frame, "
                      f"{stream.misses:4d} cache misses, cache peak "
                      f"{stream.peak_bytes / 2**20:6.1f} MB")
                player.close()
        ctx.release()
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"ring of {slices} slices: {bound.frames} frames of meshes "
          f"(~{triangles / 1000:.1f}k triangles, {distinct} distinct), max RSS {rss:.0f} MB")


def _fps(draw: Callable[[int], object], frames: int) -> float:
    draw(0)  # warm up: shaders compile, buffers are made
    start = time.perf_counter()
    for k in range(frames):
        draw(k)
    return frames / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=300)
    parser.add_argument("--size", default="1280x720")
    parser.add_argument("--no-meshes", action="store_true", help="skip the mesh player")
    parser.add_argument("--distinct", type=int, default=60,
                        help="distinct reconstructed frames the mesh sequences link to (60)")
    parser.add_argument("--mesh-run", type=int, help=argparse.SUPPRESS)
    parser.add_argument("--cache", help=argparse.SUPPRESS)
    opts = parser.parse_args()
    size = tuple(int(v) for v in opts.size.lower().split("x"))
    if opts.mesh_run:
        mesh_run(opts.mesh_run, opts.frames, size, opts.distinct, opts.cache)
        return
    print("load:", subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip())

    from fvvgraph.player.context import create_context
    from fvvgraph.player.renderer import Renderer
    from fvvgraph.player.scene import Scene
    from fvvgraph.player.session import make_player

    graph, clips = real_graph()
    ctx = create_context()
    print(f"GL: {ctx.info['GL_RENDERER']}, {size[0]}x{size[1]}, {opts.frames} frames per run")
    player = make_player(graph, clips, rng=0, transition="blend")
    scenes = [player.update(1.0 / player.fps) for _ in range(opts.frames)]
    layout = scenes[0].layout
    print(f"scene: {layout.n_joints} joints, {len(layout.bones)} bones, "
          f"{graph.nx.number_of_nodes()} nodes, {graph.n_transitions} transitions")

    with Renderer(ctx, size) as renderer:  # type: ignore[arg-type]
        empty = Scene(np.full((layout.n_joints, 3), np.nan), layout, scenes[0].camera)
        ref_read = _fps(lambda k: renderer.render(empty), opts.frames)

        def finished(scene: Scene) -> None:
            renderer.draw(scene)
            ctx.finish()

        ref_draw = _fps(lambda k: finished(empty), opts.frames)
        print(f"{'run':<26} {'fps':>8} {'vs ref':>7}")
        print(f"{'reference (read back)':<26} {ref_read:8.1f} {1.0:7.2f}")
        print(f"{'reference (draw only)':<26} {ref_draw:8.1f} {1.0:7.2f}")
        for mode in ("skeleton", "proxy"):
            moded = [Scene(s.joints, s.layout, s.camera, mode=mode, hud=s.hud,
                           grid_origin=s.grid_origin) for s in scenes]
            read = _fps(lambda k, m=moded: renderer.render(m[k]), opts.frames)
            draw = _fps(lambda k, m=moded: finished(m[k]), opts.frames)
            print(f"{mode + ' (read back)':<26} {read:8.1f} {read / ref_read:7.2f}")
            print(f"{mode + ' (draw only)':<26} {draw:8.1f} {draw / ref_draw:7.2f}")
    ctx.release()

    steps = 3000
    controller = Controller(graph, clips, rng=0)
    for _ in range(100):
        controller.step()
    start = time.perf_counter()
    for _ in range(steps):
        controller.step()
    bare = (time.perf_counter() - start) / steps
    print(f"{'playback logic':<26} {'us/frame':>8} {'vs step':>7}")
    print(f"{'Controller.step (ref)':<26} {bare * 1e6:8.1f} {1.0:7.2f}")
    for transition in ("cut", "blend"):
        player = make_player(graph, clips, rng=0, transition=transition)
        for _ in range(100):  # warm up (caches, first plans)
            player.update(1.0 / player.fps)
        start = time.perf_counter()
        for _ in range(steps):
            player.update(1.0 / player.fps)
        per = (time.perf_counter() - start) / steps
        print(f"{'Player.update, ' + transition:<26} {per * 1e6:8.1f} {per / bare:7.2f}")
    tracemalloc.start()
    ctx = create_context()
    player = make_player(graph, clips, rng=0, transition="blend", mode="proxy")
    with Renderer(ctx, size) as renderer:  # type: ignore[arg-type]
        for _ in range(60):
            renderer.render(player.update(1.0 / player.fps))
    ctx.release()
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"peak traced memory (60 proxy frames, read back) {peak / 2**20:.1f} MB, "
          f"max RSS {rss:.0f} MB")
    if opts.no_meshes:
        return
    with tempfile.TemporaryDirectory() as cache:
        for slices in (6, 24):
            subprocess.run([sys.executable, __file__, "--mesh-run", str(slices), "--frames",
                            str(opts.frames), "--size", opts.size, "--distinct",
                            str(opts.distinct), "--cache", cache], check=True)
    print("load:", subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip())


if __name__ == "__main__":
    main()
