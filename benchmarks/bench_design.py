"""Designs per second of a sweep on 1 and 2 local Dask workers, and the scaling ratio.

Run: .venv/bin/python benchmarks/bench_design.py [--designs 16]
The code path is the one `powerhead design` runs on any cluster: a LocalCluster here, started
once per worker count (its start-up and the workers' kernel warm-up are not timed).
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from powerhead.app.design.spec import spec_from_mapping
from powerhead.app.design.sweep import Engine, Store, candidate_designs

SPEC = {
    "parameters": {"a": [0.23, 0.28], "e": [0.42, 0.52], "limits.q_max": [0.88, 0.95]},
    "sampling": {"method": "lhs", "seed": 5},
    "objectives": {"maximize": ["dexterous_volume_l"]},
    "metrics": {"samples": 5000},
}


def designs_per_second(workers: int, n: int) -> float:
    spec = spec_from_mapping({**SPEC, "sampling": {**SPEC["sampling"], "n": n}})
    engine = Engine.start(None, workers)
    try:
        engine.client.wait_for_workers(workers)
        with tempfile.TemporaryDirectory() as tmp:
            store = Store.open(Path(tmp) / "results.csv", spec, resume=False)
            start = time.perf_counter()
            engine.evaluate(spec.to_dict(), candidate_designs(spec), store)
            return n / (time.perf_counter() - start)
    finally:
        engine.close()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--designs", type=int, default=16)
    args = parser.parse_args()
    rates = {w: designs_per_second(w, args.designs) for w in (1, 2)}
    for w, r in rates.items():
        print(f"{w} worker{'s' if w > 1 else ''}: {r:.3f} designs/s")
    print(f"scaling 2 workers / 1 worker: {rates[2] / rates[1]:.2f} (ideal 2.00)")


if __name__ == "__main__":
    main()
