"""Speed against accuracy (issue 10): Pareto fronts of probes, renderers and particles,
as PNGs and JSON under docs/charts/, and an advisor that reads the JSON.

    python3 bench/charts.py [--quick] [--only probes,render,particles] [--out DIR]
    python3 bench/charts.py --replot                 # the PNGs again from DIR/fronts.json
    python3 bench/charts.py --advise PROG.diderot --budget 1e-3 [--fronts DIR/fronts.json]

Measures (bench/charts_probe.py, charts_render.py, charts_particles.py say how):
  probes.png     relative RMS error of F, ∇F, ∇⊗∇F against the analytic truth versus
                 CPU ns per probe, every kernel, float and double, at several volume
                 resolutions; one Pareto front per resolution;
  render.png     RMS rgba error against a converged reference versus CPU render time,
                 Fig. 2 and the Sec. 4.1 ridge-line renderer, kernel × ray step ×
                 precision; the printed program's setting marked;
  particles.png  Appendix B: mean distance to the true torus versus CPU time, kernel ×
                 volume spacing, and marching cubes at an equal vertex count.
Times are CPU time (user + system of the child, -n 1), medians of --repeat runs taken
in rounds over all variants, so that the load of a shared machine hits all alike.
Printed and plotted, never asserted.
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT), str(ROOT / "bench")]


DEFAULT_OUT = ROOT / "docs" / "charts"
ORDER_NAMES = {0: "value", 1: "gradient", 2: "hessian"}


def machine() -> str:
    """CPU model name and core count (lscpu), for the charts' captions."""
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True, check=True).stdout
        model = next(ln.split(":", 1)[1].strip() for ln in out.splitlines() if ln.startswith("Model name"))
    except (OSError, subprocess.CalledProcessError, StopIteration):
        model = platform.processor() or "unknown CPU"
    return f"{model}, {os.cpu_count()} cores (shared)"


def measure(a: argparse.Namespace) -> dict:
    import charts_particles
    import charts_probe
    import charts_render
    settings = {"quick": a.quick, "repeat": a.repeat}
    data: dict = {"machine": machine(), "date": datetime.date.today().isoformat(), "settings": settings}
    with tempfile.TemporaryDirectory() as td:
        td = Path(td)
        os.environ["DCC_CACHE_DIR"] = str(td / "cache")
        if "probes" in a.only:
            t0 = time.perf_counter()
            res = [16, 32] if a.quick else [16, 32, 64]
            reps = 50 if a.quick else 100
            settings["probes"] = {"resolutions": res, "reps": reps, "strands": charts_probe.GRID ** 3}
            data["probes"] = charts_probe.measure(_sub(td, "p"), res, a.repeat, reps)
            print(f"probes: {time.perf_counter() - t0:.0f} s", flush=True)
        if "render" in a.only:
            t0 = time.perf_counter()
            img = 64 if a.quick else 96
            steps = [0.02, 0.01, 0.005] if a.quick else [0.04, 0.02, 0.01, 0.005, 0.0025]
            rounds = min(a.repeat, 3)  # the renders are long enough to vary less
            settings["render"] = {"res": img, "steps": steps, "ref_step": charts_render.REF_STEP,
                                      "paper": charts_render.PAPER, "repeat": rounds}
            data["render"], data["render_floor"] = charts_render.measure(_sub(td, "r"), img, steps, rounds)
            print(f"render: {time.perf_counter() - t0:.0f} s", flush=True)
        if "particles" in a.only:
            t0 = time.perf_counter()
            data["particles"] = charts_particles.measure(_sub(td, "b"), max(1, a.repeat // 2))
            print(f"particles: {time.perf_counter() - t0:.0f} s", flush=True)
    return data


def _sub(td: Path, name: str) -> Path:
    (td / name).mkdir()
    return td / name


def pareto(recs: list[dict], cost: str, err: str) -> list[dict]:
    """The records no other record beats in both cost and error, by increasing cost
    (an error within 1% of a cheaper record's counts as no better: run-to-run noise)."""
    front, best = [], float("inf")
    for r in sorted(recs, key=lambda r: (r[cost], r[err])):
        if r[err] < 0.99 * best:
            front.append(r)
            best = r[err]
    return front


def probe_order(text: str) -> int:
    """Highest derivative order a program probes directly: 2 for ∇⊗∇, 1 for ∇, else 0."""
    flat = text.replace(" ", "")
    return 2 if "∇⊗∇" in flat else 1 if "∇" in flat else 0


def advise(program: Path, budget: float, fronts: dict) -> list[str]:
    """Lines naming, for the program's probe order and each measured setting, the cheapest
    measured choice whose error is within budget."""
    text = program.read_text()
    order = ORDER_NAMES[probe_order(text)]
    lines = [(f"{program.name}: probes up to the {order}; fronts measured {fronts['date']} on "
             f"{fronts['machine']}"), f"probes (relative RMS error <= {budget:g}):"]
    by_n: dict = {}
    for r in fronts.get("probes", []):
        if r["order"] == order:
            by_n.setdefault(r["N"], []).append(r)
    for n, recs in sorted(by_n.items()):
        ok = [r for r in recs if r["err"] <= budget]
        if ok:
            b = min(ok, key=lambda r: r["ns"])
            lines.append(f"  {n}³ test volume ({2.0944 / b['h']:.0f} samples per shortest wavelength): "
                         f"{b['kernel']}, {b['precision']}: {b['ns']:.0f} ns/probe, error {b['err']:.2g}")
        else:
            best = min(recs, key=lambda r: r["err"])
            lines.append(f"  {n}³ samples: no kernel meets it (best {best['kernel']}, {best['precision']}: "
                         f"{best['err']:.2g}); sample the data finer")
    if "input real rayStep" in text and fronts.get("render"):
        prog = "ridge_line" if order == "hessian" else "fig2"
        recs = [r for r in fronts["render"] if r["program"] == prog]
        ok = [r for r in recs if r["err"] <= budget]
        lines.append(f"rendering like {prog} (RMS rgba error <= {budget:g}, {recs[0]['res']}² image):")
        if ok:
            b = min(ok, key=lambda r: r["seconds"])
            lines.append(f"  {b['kernel']}, rayStep {b['step']:g}, {b['precision']}: {b['seconds']:.2f} s CPU, "
                         f"error {b['err']:.2g}")
        else:
            best = min(recs, key=lambda r: r["err"])
            lines.append(f"  none measured meets it (best {best['kernel']}, rayStep {best['step']:g}, "
                         f"{best['precision']}: {best['err']:.2g}; the reference's own error is about "
                         f"{fronts['render_floor'][prog]:.2g})")
    if "spatial" in text or "sphere(" in text:
        lines.append("particles: see particles.png (distance to the surface against time, per kernel)")
    return lines


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="reduced sizes and repeats (about 2 minutes)")
    ap.add_argument("--repeat", type=int, default=None, help="timed runs per variant (default 5, quick 2)")
    ap.add_argument("--only", default="probes,render,particles")
    ap.add_argument("--out", type=Path, default=DEFAULT_OUT)
    ap.add_argument("--replot", action="store_true", help="plot DIR/fronts.json again, measure nothing")
    ap.add_argument("--advise", type=Path, metavar="PROGRAM")
    ap.add_argument("--budget", type=float, default=1e-3)
    ap.add_argument("--fronts", type=Path, help="fronts JSON for --advise (default OUT/fronts.json)")
    a = ap.parse_args()
    if a.advise:
        fronts = json.loads((a.fronts or a.out / "fronts.json").read_text())
        print("\n".join(advise(a.advise, a.budget, fronts)))
        return
    a.only = set(a.only.split(","))
    if a.repeat is None:
        a.repeat = 2 if a.quick else 5
    a.out.mkdir(parents=True, exist_ok=True)
    path = a.out / "fronts.json"
    if a.replot:
        data = json.loads(path.read_text())
    else:
        t0 = time.perf_counter()
        data = measure(a)
        if path.exists():              # keep the parts not measured this time
            data = {**json.loads(path.read_text()), **data}
        path.write_text(json.dumps(data, indent=1) + "\n")
        print(f"measured in {time.perf_counter() - t0:.0f} s; wrote {path}")
    import charts_plot  # matplotlib (the bench extra): only where the charts are drawn

    for png in charts_plot.plot_all(data, a.out, pareto):
        print(f"wrote {png}")


if __name__ == "__main__":
    main()
