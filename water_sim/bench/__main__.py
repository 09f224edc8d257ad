"""``python -m water_sim.bench <what> [--json] [--repeats N] [--sizes ...] [--minutes M]``."""
import argparse
import functools
import sys

from water_sim.bench import bodies, budget, camera, node, ocean, optics, particle_surface, pool, scene, soak, sph

BENCHES = {"ocean": ocean.run, "node": node.run, "pool": pool.run, "sph": sph.run, "optics": optics.run,
           "scene": scene.run, "soak": soak.run, "budget": budget.run, "camera": camera.run,
           "bodies": bodies.run, "particle_surface": particle_surface.run}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m water_sim.bench", description=__doc__)
    parser.add_argument("what", choices=sorted(BENCHES), help="which benchmark to run")
    parser.add_argument("--json", action="store_true", help="one JSON object per line")
    parser.add_argument("--repeats", type=int, default=None, help="timed repeats per size (default: per size)")
    parser.add_argument("--sizes", type=int, nargs="*", default=None, help="grid sizes to run (default: all)")
    parser.add_argument("--minutes", type=float, default=1.0, help="soak: how long the scene runs (default 1)")
    parser.add_argument("--record", default=None, help="soak: also save the scene to this Rerun file")
    args = parser.parse_args(argv)
    bench = BENCHES[args.what]
    if args.what == "soak":
        bench = functools.partial(bench, minutes=args.minutes, record=args.record)
    for result in bench(repeats=args.repeats, sizes=args.sizes):
        print(result.as_json() if args.json else result.as_text(), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
