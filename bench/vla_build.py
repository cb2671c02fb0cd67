"""Benchmark: build the VLA stick model and its 40 fictitious-mass modes (no cache), then load from cache.

    /work/venv/bin/python bench/vla_build.py

Prints times and the cold/warm ratio; never asserts on time (target: cold build < 5 s).
"""
import os
import tempfile
import time


def run(repeats: int = 3) -> dict:
    from models.vla import build_structure
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        os.environ["FREEPLAY_CACHE"] = tmp
        for v in ("actuator", "bush"):
            cold = []
            for _ in range(repeats):
                t = time.perf_counter()
                build_structure(v, n_modes=40, cache=False)
                cold.append(time.perf_counter() - t)
            build_structure(v, n_modes=40, cache=True)          # writes the cache
            t = time.perf_counter()
            build_structure(v, n_modes=40, cache=True)
            warm = time.perf_counter() - t
            out[v] = {"cold_s": min(cold), "warm_s": warm, "ratio": min(cold) / warm}
    return out


if __name__ == "__main__":
    t0 = time.perf_counter()
    import models.vla  # noqa: F401  (import time reported separately)
    print(f"import: {time.perf_counter() - t0:.2f} s")
    for v, r in run().items():
        print(f"{v:9s} build + 40 FM modes + FM checks: {r['cold_s']:.2f} s (no cache), "
              f"from cache {r['warm_s'] * 1e3:.1f} ms, ratio {r['ratio']:.0f}x")
