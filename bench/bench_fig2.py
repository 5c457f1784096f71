"""Benchmark: the paper's Fig. 2 renderer on the Möbius volume (printed, never asserted).

Measures, in one process on one machine:
  * compile time, cold (empty cache) and cached (unchanged program);
  * render wall time at 512x512, rayStep 0.005, with -n 1 and -n 2 (median of runs);
  * the same render by the vectorized numpy baseline (bench/numpy_fig2.py),
    scaled from a smaller image when --numpy-res is below 512;
and prints the 2-thread speedup and the dcc/numpy ratio.

    python3 bench/bench_fig2.py [--res 512] [--step 0.005] [--repeat 3] [--numpy-res 128]
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from dcc.data import synth


def timed(cmd: list[str], env: dict | None = None, cwd: Path | None = None) -> float:
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, env=env, cwd=cwd, capture_output=True)
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--res", type=int, default=512)
    ap.add_argument("--step", type=float, default=0.005)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--numpy-res", type=int, default=128)
    a = ap.parse_args()
    cam = synth.MOBIUS_CAMERA
    with tempfile.TemporaryDirectory() as td:
        td = Path(td)
        vol = td / "mobius.nrrd"
        synth.write_nrrd(synth.mobius(), vol)
        env = dict(os.environ, DCC_CACHE_DIR=str(td / "cache"))
        src = ROOT / "programs/paper/fig2.diderot"
        exe = td / "fig2"
        cold = timed([sys.executable, "-m", "dcc", str(src), "-o", str(exe)], env)
        cached = [timed([sys.executable, "-m", "dcc", str(src), "-o", str(exe)], env) for _ in range(3)]
        args = [str(exe), "-camEye", *map(str, cam.camEye), "-camDepth", str(cam.camDepth),
                "-camFOV", str(cam.camFOV), "-imgRes", str(a.res), "-rayStep", str(a.step),
                "-thick", str(cam.thick), "-v0", str(cam.v0), "-vol", str(vol), "-o", str(td / "o.nrrd")]
        t1 = [timed(args + ["-n", "1"]) for _ in range(a.repeat)]
        t2 = [timed(args + ["-n", "2"]) for _ in range(a.repeat)]
        sys.path.insert(0, str(ROOT / "bench"))
        from numpy_fig2 import render

        from tests.oracles.raycast_np import render_file
        t0 = time.perf_counter()
        render(str(vol), cam.camEye, cam.camDepth, cam.camFOV, a.numpy_res, a.step, cam.thick, cam.v0)
        tnp = (time.perf_counter() - t0) * (a.res / a.numpy_res) ** 2
        small = 48
        t0 = time.perf_counter()
        render_file(vol, camEye=cam.camEye, camDepth=cam.camDepth, camFOV=cam.camFOV, imgRes=small,
                    rayStep=a.step, thick=cam.thick, v0=cam.v0)
        tlock = (time.perf_counter() - t0) * (a.res / small) ** 2
        ref = reference_comparable(td, env)
        scaling = [(r, *time_and_rss(args, r)) for r in (128, 256, 512)]
    m1, m2 = statistics.median(t1), statistics.median(t2)
    print(f"Fig. 2, Möbius 64x64x32, {a.res}x{a.res}, rayStep {a.step}")
    print(f"compile cold        {cold:8.3f} s")
    print(f"compile cached      {statistics.median(cached):8.3f} s (median of 3)")
    print(f"render -n 1         {m1:8.3f} s (median of {a.repeat})")
    print(f"render -n 2         {m2:8.3f} s (median of {a.repeat})")
    print(f"2-thread speedup    {m1 / m2:8.2f}x")
    print(f"numpy, optimized    {tnp:8.3f} s (bench/numpy_fig2.py at {a.numpy_res}^2, scaled by pixels)")
    print(f"numpy, lockstep     {tlock:8.3f} s (tests/oracles/raycast_np.py at {small}^2, scaled)")
    print(f"dcc -n 2 vs numpy   {tnp / m2:8.1f}x (optimized), {tlock / m2:8.1f}x (lockstep) faster")
    print("scaling with image size (-n 2): res, wall s, max RSS MiB, ns per ray")
    for r, wall, rss in scaling:
        print(f"    {r:4d}  {wall:7.3f}  {rss:7.1f}  {wall / r / r * 1e9:8.0f}")
    print(f"reference-comparable work (bspln5, 60^3 volume, 400x400, rayStep 0.01, -n 2): "
          f"{ref:.3f} s (the original compiler's code: about 7 s on this class of machine)")


def time_and_rss(args: list[str], res: int) -> tuple[float, float]:
    """Wall time and peak resident memory of one render at res x res (GNU time)."""
    a = list(args)
    a[a.index("-imgRes") + 1] = str(res)
    r = subprocess.run(["/usr/bin/time", "-f", "%e %M", *a, "-n", "2"], capture_output=True,
                       text=True, check=True)
    wall, kib = r.stderr.split()[-2:]
    return float(wall), float(kib) / 1024


def reference_comparable(td: Path, env: dict) -> float:
    """The paper-style renderer the original compiler's figure refers to: bspln5 on 60^3."""
    text = (ROOT / "programs/paper/fig2.diderot").read_text()
    text = text.replace("field#2(3)[] F = bspln3", "field#4(3)[] F = bspln5")
    src = td / "fig2_bspln5.diderot"
    src.write_text(text)
    exe = td / "fig2_bspln5"
    subprocess.run([sys.executable, "-m", "dcc", str(src), "-o", str(exe)], check=True, env=env)
    vol = td / "mobius60.nrrd"
    synth.write_nrrd(synth.mobius(shape=(60, 60, 60), spacing=1 / 30), vol)
    cam = synth.MOBIUS_CAMERA
    args = [str(exe), "-camEye", *map(str, cam.camEye), "-camDepth", str(cam.camDepth),
            "-camFOV", str(cam.camFOV), "-imgRes", "400", "-rayStep", "0.01", "-thick", str(cam.thick),
            "-v0", str(cam.v0), "-vol", str(vol), "-o", str(td / "o5.nrrd"), "-n", "2"]
    return statistics.median(timed(args) for _ in range(3))


if __name__ == "__main__":
    main()
