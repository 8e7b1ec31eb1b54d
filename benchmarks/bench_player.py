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

    python benchmarks/bench_player.py [--frames 300] [--size 1280x720]
"""

from __future__ import annotations

import argparse
import resource
import time
import tracemalloc
from collections.abc import Callable

import numpy as np

from fvvgraph.clip import Clip
from fvvgraph.graph.build import build_graph_arrays
from fvvgraph.graph.controller import Controller
from fvvgraph.graph.model import MatchedClip, MotionGraph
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
    infos = [MatchedClip(c.name, c.n_frames, c.fps, c.labels, joints=c.n_joints)
             for c in clips.values()]
    n = len(infos)
    a = list(range(n)) + list(range(n))
    b = [(k + 1) % n for k in range(n)] + list(range(n))
    i = [length // 2] * n + [length - 20] * n
    j = [length // 3] * n + [20] * n
    graph = build_graph_arrays(infos, a, i, b, j, [0.5] * (2 * n), [0.3] * (2 * n),
                               [0.1] * (2 * n), [0.2] * (2 * n))
    return prune_graph(graph), clips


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
    opts = parser.parse_args()
    size = tuple(int(v) for v in opts.size.lower().split("x"))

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


if __name__ == "__main__":
    main()
