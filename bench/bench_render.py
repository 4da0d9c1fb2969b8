"""
Egocentric rendering throughput per rig (native and training size, with and without DR).

Also the cost of each domain randomization factor alone.

Run from the repository root with the environment sourced:
    python bench/bench_render.py [--frames 20] [--repeats 3] [--rigs quest2,aria]
    python bench/bench_render.py --factors   # also time each factor alone (training size)

Prints medians over repeats of frames/s (all views of a frame) and views/s, and the ratio to
the run without randomization side by side. One process, the machine's GL (EGL + Mesa).
"""

import argparse
from dataclasses import replace
import statistics
import time

from simxr_data.core.egocentric import EgocentricRenderer, RenderConfig
from simxr_data.core.randomization import RandomizationConfig, sample
from simxr_sensors.core.rig_file import find_rig
from simxr_sim.core.reference import load_motion, ReferenceTrack


def _rate(renderer, track, frames, config):
    n = len(renderer.cameras)
    rands = [None if config is None else sample(config, (0, i), n) for i in range(frames)]
    renderer.render(track.body_pos[0], track.body_quat[0], rands[0])  # warm up
    start = time.perf_counter()
    for i in range(frames):
        k = i % track.num_frames
        renderer.render(track.body_pos[k], track.body_quat[k], rands[i])
    return frames / (time.perf_counter() - start)


def main():
    """Print the throughput table."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--frames', type=int, default=20)
    parser.add_argument('--repeats', type=int, default=3)
    parser.add_argument('--rigs', default='quest2,aria')
    parser.add_argument('--factors', action='store_true')
    args = parser.parse_args()
    track = ReferenceTrack(load_motion('procedural:walk:4'), 30.0)
    for name in args.rigs.split(','):
        rig = find_rig(name)
        for resolution in ('training', 'native'):
            with EgocentricRenderer(rig, RenderConfig(resolution=resolution)) as renderer:
                cam = renderer.cameras[0]
                base = statistics.median(_rate(renderer, track, args.frames, None)
                                         for _ in range(args.repeats))
                full = statistics.median(_rate(renderer, track, args.frames,
                                               RandomizationConfig())
                                         for _ in range(args.repeats))
                views = len(renderer.cameras)
                print(f'{name:7s} {resolution:8s} {views} x {cam.width}x{cam.height} '
                      f'({len(renderer.plan.faces)} faces, atlas {renderer.plan.atlas_size}): '
                      f'no DR {base:6.1f} frames/s = {views * base:6.1f} views/s | '
                      f'DR {full:6.1f} frames/s ({full / base:4.2f}x)')
                if args.factors and resolution == 'training':
                    off = RandomizationConfig.off()
                    for factor in RandomizationConfig.factor_names():
                        rate = statistics.median(_rate(
                            renderer, track, args.frames, replace(off, **{factor: True}))
                            for _ in range(args.repeats))
                        print(f'    only {factor:17s} {rate:6.1f} frames/s '
                              f'({1e3 / rate - 1e3 / base:+6.2f} ms/frame vs no DR)')


if __name__ == '__main__':
    main()
