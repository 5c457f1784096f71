"""Benchmark: the paper's Appendix B particle system (printed, never asserted).

Measures, in one process on one machine (medians of --repeat runs):

1. Appendix B as printed (bspln3, --double) on a radius-0.5 sphere (f = |x|,
   40^3 samples, spacing 0.05) from 300 random seeds with -fStrTh 0.01
   -tipd 0.1 -fsEps 0.05, the other inputs at their defaults: time to
   convergence, particles, supersteps, time per superstep, -n 1 and -n 2.
   (The setting of the original compiler's 0.25-0.37 s figure; its volume
   and seeds are not published, so compare orders of magnitude only.)
2. Appendix B with c4hexic on a torus (R 0.7, r 0.3, 48x48x24, spacing 0.05),
   tipd 0.069 (about 2000 particles), against teem's `puller` (c4hexic,
   isosurface constraint) and against scikit-image marching cubes on the
   analytic field at an equal vertex count: time, count, uniformity (CoV of
   nearest-neighbour distances) and mean / max distance to the true surface.
3. Scaling: time per superstep with 1k, 10k and 100k particles seeded on the
   sphere (tipd for a hexagonal packing of that count), from the difference of
   runs with -l 5 and -l 25, and the peak memory per particle.

    python3 bench/bench_particles.py [--repeat 5] [--no-scaling] [--no-puller]

puller comes from Debian's teem-apps (`apt-get install teem-apps`; the script
tries that when it runs as root and puller is missing); marching cubes from
scikit-image (`pip install -e '.[bench]'`).  Either is skipped if absent.
"""

from __future__ import annotations

import argparse
import math
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from dcc.data import points, synth  # noqa: E402

APPB = ROOT / "programs" / "paper" / "appB.diderot"
R_MAJOR, R_MINOR = 0.7, 0.3


def compile_appB(td: Path, kernel: str) -> Path:
    text = APPB.read_text()
    if kernel == "c4hexic":
        text = text.replace("field#2(3)[] F = bspln3", "field#4(3)[] F = c4hexic")
    src = td / f"appB_{kernel}.diderot"
    src.write_text(text)
    exe = td / f"appB_{kernel}"
    subprocess.run([sys.executable, "-m", "dcc", str(src), "-o", str(exe), "--double"], check=True)
    return exe


def run(cmd: list[str]) -> tuple[float, str, str]:
    t0 = time.perf_counter()
    r = subprocess.run(cmd, check=True, capture_output=True, text=True)
    return time.perf_counter() - t0, r.stdout, r.stderr


def peak_rss_mib(cmd: list[str]) -> tuple[float, int]:
    """Peak resident memory of one run, as the program reports it with -v, and the
    size of one strand's state."""
    _, _, err = run(cmd + ["-v"])
    return (float(re.findall(r"peak memory ([0-9.]+) MiB", err)[-1]),
            int(re.findall(r"strands of (\d+) bytes", err)[0]))


def supersteps(stderr: str) -> int:
    return int(re.findall(r"superstep (\d+):", stderr)[-1])


def read_points(path: Path) -> np.ndarray:
    return points.read_points(path)[0]


def nn_cov(x: np.ndarray) -> float:
    from scipy.spatial import cKDTree
    d, _ = cKDTree(x).query(x, 2)
    return float(d[:, 1].std() / d[:, 1].mean())


def torus_distance(x: np.ndarray) -> np.ndarray:
    return np.abs(np.hypot(np.hypot(x[:, 0], x[:, 1]) - R_MAJOR, x[:, 2]) - R_MINOR)


def converge(exe: Path, args: list[str], repeat: int) -> dict:
    out = {}
    for n in (1, 2):
        times = []
        for _ in range(repeat):
            t, _, err = run([str(exe), *args, "-n", str(n), "-v"])
            times.append(t)
        out[n] = statistics.median(times)
    out["steps"] = supersteps(err)
    return out


def line(name: str, r: dict, count: int) -> str:
    return (f"{name:30s} {r[1]:7.3f} s  {r[2]:7.3f} s  {r[1] / r[2]:5.2f}x  {count:6d} particles  "
            f"{r['steps']:5d} supersteps  {1e3 * r[1] / r['steps']:6.3f} ms/superstep (-n 1)")


def puller(td: Path, vol: Path, target: int, repeat: int) -> tuple[float, np.ndarray, str] | None:
    exe = shutil.which("teem-puller") or shutil.which("puller")
    if exe is None and os.geteuid() == 0 and shutil.which("apt-get"):
        subprocess.run(["apt-get", "install", "-y", "-q", "teem-apps"], capture_output=True)
        exe = shutil.which("teem-puller") or shutil.which("puller")
    if exe is None:
        return None
    out = td / "puller.nrrd"
    # isosurface constraint at f = r, c4hexic and its derivatives; irad sized for ~target points
    irad = 0.04 * math.sqrt(1750 / target)
    cmd = [exe, "-vol", f"{vol}:scalar:V", "-info", f"isoval-c:V:val:{R_MINOR}:1", "isogvec:V:gvec",
           "isohess:V:hess", "-k00", "c4h", "-k11", "c4hd", "-k22", "c4hdd", "-np", str(target),
           "-irad", f"{irad:.4f}", "-o", str(out), "-v", "0"]
    times = [run(cmd)[0] for _ in range(repeat)]
    x = read_points_any(out)
    return statistics.median(times), x, " ".join(cmd[1:]).replace(str(td) + "/", "")


def read_points_any(path: Path) -> np.ndarray:
    import nrrd
    d, _ = nrrd.read(str(path), index_order="C")
    return np.asarray(d, dtype=np.float64)[:, :3]


def marching_cubes(target: int) -> tuple[np.ndarray, float] | None:
    """Vertices of scikit-image marching cubes on the analytic torus field sampled at
    the spacing that gives about `target` vertices."""
    try:
        from skimage.measure import marching_cubes as mc
    except ImportError:
        return None

    def verts(h: float) -> np.ndarray:
        lo = np.array([-1.1, -1.1, -0.45])
        n = np.ceil((-2 * lo) / h).astype(int) + 1
        g = [lo[a] + h * np.arange(n[a]) for a in range(3)]
        X, Y, Z = np.meshgrid(*g, indexing="ij")
        f = np.hypot(np.hypot(X, Y) - R_MAJOR, Z)
        v, _, _, _ = mc(f, level=R_MINOR, spacing=(h, h, h))
        return v + lo
    lo, hi = 0.01, 0.2
    for _ in range(40):                # vertex count falls as the spacing grows
        h = math.sqrt(lo * hi)
        v = verts(h)
        if abs(len(v) / target - 1) < 0.02:
            break
        lo, hi = (h, hi) if len(v) > target else (lo, h)
    return v, h


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--no-scaling", action="store_true")
    ap.add_argument("--no-puller", action="store_true")
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as td:
        td = Path(td)
        os.environ["DCC_CACHE_DIR"] = str(td / "cache")
        exe3, exe4 = compile_appB(td, "bspln3"), compile_appB(td, "c4hexic")
        sph, tor = td / "sphere.nrrd", td / "torus.nrrd"
        synth.write_nrrd(synth.sphere(), sph)
        synth.write_nrrd(synth.torus(), tor)

        print("1. Appendix B as printed (bspln3, --double), radius-0.5 sphere, 300 random seeds,")
        print("   -fStrTh 0.01 -tipd 0.1 -fsEps 0.05     -n 1       -n 2      speedup")
        seeds = td / "sphere-seeds.nrrd"
        points.write_seeds(sph, seeds, 300, double=True)
        args = ["-vol", str(sph), "-ipos", str(seeds), "-isoval", "0.5", "-fStrTh", "0.01", "-tipd", "0.1",
                "-fsEps", "0.05", "-o", str(td / "s.nrrd")]
        r = converge(exe3, args, a.repeat)
        print(line("   sphere", r, len(read_points(td / "s.nrrd"))))

        print("\n2. Torus (R 0.7, r 0.3), about 2000 particles; distances to the true surface in voxels (0.05)")
        seeds = td / "torus-seeds.nrrd"
        points.write_seeds(tor, seeds, 600, double=True)
        args = ["-vol", str(tor), "-ipos", str(seeds), "-isoval", str(R_MINOR), "-fStrTh", "0.01",
                "-tipd", "0.069", "-fsEps", "0.05", "-o", str(td / "t.nrrd")]
        r = converge(exe4, args, a.repeat)
        x = read_points(td / "t.nrrd")
        print(line("   dcc App. B (c4hexic)", r, len(x)))
        rows = [("dcc App. B, c4hexic", r[1], x)]
        rows.append(("dcc App. B, bspln3", converge(exe3, args, a.repeat)[1], read_points(td / "t.nrrd")))
        if not a.no_puller:
            p = puller(td, tor, len(x), a.repeat)
            if p is None:
                print("   (puller not found: install Debian's teem-apps for the side-by-side line)")
            else:
                rows.append(("teem puller, c4hexic", p[0], p[1]))
                print(f"   puller {p[2]}")
        m = marching_cubes(len(x))
        if m is None:
            print("   (scikit-image not installed: pip install -e '.[bench]' for the marching-cubes line)")
        else:
            rows.append((f"marching cubes, h={m[1]:.4f}", float("nan"), m[0]))
        print(f"   {'method':28s} {'time -n 1':>10s} {'points':>7s} {'CoV nn':>7s} {'mean dist':>10s} "
              f"{'max dist':>9s}")
        for name, t, pts in rows:
            dist = torus_distance(pts) / 0.05
            ts = f"{t:8.3f} s" if t == t else "       -  "
            print(f"   {name:28s} {ts:>10s} {len(pts):7d} {nn_cov(pts):7.3f} {dist.mean():10.2e} "
                  f"{dist.max():9.2e}")

        if a.no_scaling:
            return
        print("\n3. Scaling (App. B, bspln3, -n 1, particles seeded on the sphere at hexagonal spacing)")
        print(f"   {'particles':>9s} {'ms/superstep':>13s} {'us/particle/step':>17s} {'peak RSS':>10s}")
        rng = np.random.default_rng(0)
        base = None
        for n in (1000, 10000, 100000):
            p = rng.normal(size=(n, 3))
            p = 0.5 * p / np.linalg.norm(p, axis=1, keepdims=True)
            seeds = td / f"surf{n}.nrrd"
            points.write_points(p, seeds)
            tipd = math.sqrt(math.pi / (math.sqrt(3) / 2 * n))
            args = [str(exe3), "-vol", str(sph), "-ipos", str(seeds), "-isoval", "0.5", "-fStrTh", "0.01",
                    "-tipd", f"{tipd:.6g}", "-fsEps", "0.05", "-o", str(td / "x.nrrd"), "-n", "1"]
            short = statistics.median(run(args + ["-l", "5"])[0] for _ in range(3))
            long = statistics.median(run(args + ["-l", "25"])[0] for _ in range(3))
            per = (long - short) / 20
            rss, size = peak_rss_mib(args + ["-l", "5"])
            if base is None:
                base = (n, rss)
            print(f"   {n:9d} {1e3 * per:13.3f} {1e6 * per / n:17.3f} {rss:8.1f} MiB")
        print(f"   memory per particle: {(rss - base[1]) * 2**20 / (n - base[0]):.0f} bytes "
              f"(a strand's state is {size} bytes; two copies, the k-d tree and its positions)")


if __name__ == "__main__":
    main()
