"""maizedem's bonded-stalk benchmark side by side with Yade and LAMMPS, in one session.

Speed ratios only mean something from one session on one machine (its speed drifts within a
day), so every repetition runs every configuration once, rep-major: Yade 1 and 2 threads,
LAMMPS 1 rank and 2 MPI ranks, maizedem 1 and 2 threads, then the next repetition. Medians
of particle-steps per second, and the ratios against LAMMPS, go to stdout as a markdown table
and to `OUT/summary.json`.

    cp -r ../shared/peers /tmp/peers && (cd /tmp/peers && bash setup.sh)   # once
    python3 -m maizedem.bench_peers --peers /tmp/peers --reps 3 --out out/bench_peers

The peers are timed by their own scripts (`run_bench.sh` of that folder: Yade's `O.run`
time, LAMMPS's "Loop time"); maizedem by its own `bench_stalk` (the timed steps only). All
solve the problem of `stalk_common.py` (9990 spheres, 19 962 bonds, 2000 steps).
"""

import argparse
import json
import os
import pathlib
import re
import statistics
import subprocess
import sys
import time

REPO = pathlib.Path(__file__).resolve().parents[2]
PEER_CONFIGS = ["yade_j1", "yade_j2", "lammps_1x1", "lammps_2mpi"]
OURS = {"maizedem_t1": 1, "maizedem_t2": 2}


def load_average():
    return os.getloadavg()[0]


def build_ours():
    cmd = ["cargo", "build", "--release", "-p", "maizedem-core", "--features", "parallel", "--example", "bench_stalk"]
    print("building:", " ".join(cmd), flush=True)
    subprocess.run(cmd, cwd=REPO, check=True)
    target = pathlib.Path(os.environ.get("CARGO_TARGET_DIR", REPO / "target"))
    if not target.is_absolute():
        target = REPO / target
    return target / "release" / "examples" / "bench_stalk"


def peer_rate(name, out_text):
    """Particle-steps/s of one peer run from its output."""
    if name.startswith("yade"):
        r = json.loads([l for l in out_text.splitlines() if l.startswith("RESULT ")][0][7:])
        return r["spheres"] * r["steps"] / r["loop_s"]
    loops = re.findall(r"Loop time of (\S+) on (\d+) procs for (\d+) steps with (\d+) atoms", out_text)
    lt, _, steps, atoms = loops[1]  # the second run is the timed one
    return int(atoms) * int(steps) / float(lt)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--peers", required=True, help="a writable copy of ../shared/peers on which setup.sh has run")
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--out", default="out/bench_peers")
    args = ap.parse_args(argv)
    peers = pathlib.Path(args.peers).resolve()
    out = pathlib.Path(args.out).resolve()
    out.mkdir(parents=True, exist_ok=True)
    if not (peers / "run_bench.sh").is_file():
        ap.error(f"{peers} has no run_bench.sh (copy ../shared/peers there and run its setup.sh)")
    binary = build_ours()
    rates = {c: [] for c in PEER_CONFIGS + list(OURS)}
    loads = []
    for rep in range(1, args.reps + 1):
        rep_dir = out / f"rep{rep}"
        for c in PEER_CONFIGS:
            t0 = time.time()
            env = dict(os.environ, RUNS_DIR=str(rep_dir))
            subprocess.run(["bash", str(peers / "run_bench.sh"), "1", c], cwd=peers, env=env, check=True,
                           stdout=subprocess.DEVNULL)
            rates[c].append(peer_rate(c, (rep_dir / f"{c}.1.out").read_text()))
            loads.append(load_average())
            print(f"rep {rep} {c}: {rates[c][-1]:.3e} particle-steps/s ({time.time() - t0:.0f} s, load {loads[-1]:.2f})", flush=True)
        for c, threads in OURS.items():
            env = dict(os.environ, STALK_THREADS=str(threads))
            r = subprocess.run([str(binary)], env=env, check=True, capture_output=True, text=True)
            (rep_dir / f"{c}.out").write_text(r.stdout)
            res = json.loads([l for l in r.stdout.splitlines() if l.startswith("RESULT ")][0][7:])
            assert res["threads"] == threads, res
            rates[c].append(res["particle_steps_per_s"])
            loads.append(load_average())
            print(f"rep {rep} {c}: {rates[c][-1]:.3e} particle-steps/s (load {loads[-1]:.2f})", flush=True)
    med = {c: statistics.median(v) for c, v in rates.items()}
    rows = [
        ("maizedem, 1 thread", "maizedem_t1"), ("maizedem, 2 threads", "maizedem_t2"),
        ("LAMMPS BPM, 1 rank", "lammps_1x1"), ("LAMMPS BPM, 2 MPI ranks", "lammps_2mpi"),
        ("Yade, 1 thread", "yade_j1"), ("Yade, 2 threads", "yade_j2"),
    ]
    lines = [f"Bonded stalk, 9990 spheres, medians of {args.reps} (rep-major), load average {min(loads):.2f}–{max(loads):.2f}",
             "", "| code | particle-steps/s | runs | vs LAMMPS 1 rank | vs LAMMPS 2 ranks |", "|---|---|---|---|---|"]
    for label, c in rows:
        lines.append(f"| {label} | {med[c]:.3e} | {' / '.join(f'{x:.2e}' for x in rates[c])} | "
                     f"{med[c] / med['lammps_1x1']:.2f}× | {med[c] / med['lammps_2mpi']:.2f}× |")
    lines.append("")
    lines.append(f"maizedem 2 threads / 1 thread: {med['maizedem_t2'] / med['maizedem_t1']:.2f}×")
    text = "\n".join(lines)
    print(text)
    (out / "summary.md").write_text(text + "\n")
    (out / "summary.json").write_text(json.dumps({"rates": rates, "medians": med, "load_average": loads}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
