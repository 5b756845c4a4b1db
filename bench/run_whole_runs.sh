#!/usr/bin/env bash
# Whole-run timings (docs/performance.md, "Whole runs"): the paper's sample
# (examples/compression.yaml) compressed to STRAIN (default 0.3, a few minutes) on 1 and on
# all cores, then a summary per run (wall time, increments, Newton iterations, cut-backs,
# strain, work balance, stabilization share, the time split of metadata.json with the shares
# of the time, peak memory) in bench/results/whole_runs.json.
# Run it on an otherwise idle machine. STRAIN=0.9 for the whole test (about 10 minutes a run).
# THREADS="1" runs one thread count only; SET="key=value ..." adds `--set` overrides to every
# run (the summary records them), e.g. the energy check of docs/theory.md section 6:
#   STRAIN=0.9 THREADS=1 SET="loading.line_search=true compression.max_energy_loss=5e-3" \
#     NAME=whole_runs_energy_check bash bench/run_whole_runs.sh
# NAME names the summary (bench/results/NAME.json; default whole_runs).
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

strain=${STRAIN:-0.3}
cores=$(nproc 2>/dev/null || echo 2)
name=${NAME:-whole_runs}
overrides=()
for kv in ${SET:-}; do overrides+=(--set "$kv"); done
cmake --preset release
cmake --build build/release -j"$cores" --target entangle
mkdir -p bench/results
runs=()
for threads in ${THREADS:-1 $cores}; do
  out="bench/results/${name}_t${threads}"
  rm -rf "$out"
  start=$(date +%s.%N)
  build/release/apps/entangle/entangle run examples/compression.yaml -o "$out" -q \
    --threads "$threads" --set compression.strain="$strain" "${overrides[@]}" || true
  end=$(date +%s.%N)
  runs+=("$out:$threads:$start:$end")
done
/usr/bin/python3 - "$strain" "$name" "${SET:-}" "${runs[@]}" <<'PY'
import csv, json, platform, sys
strain = float(sys.argv[1])
name = sys.argv[2]
summary = {"case": "examples/compression.yaml", "strain_asked": strain,
           "overrides": sys.argv[3].split(),
           "machine": platform.processor() or platform.machine(), "runs": []}
for spec in sys.argv[4:]:
    folder, threads, start, end = spec.rsplit(":", 3)
    wall = float(end) - float(start)
    rows = list(csv.DictReader(open(f"{folder}/history.csv")))
    last = rows[-1]
    work = float(last["external_work"])
    stored = (float(last["elastic_energy"]) + float(last["friction_dissipation"])
              + float(last["stabilization_energy"]))
    iterations = sum(int(r["newton_iterations"]) for r in rows)
    meta = json.load(open(f"{folder}/metadata.json"))
    split = meta.get("time_split_s", {})
    total = split.get("total", 0.0)
    summary["runs"].append({
        "threads": int(threads), "wall_s": round(wall, 2),
        "strain_reached": float(last["strain"]), "increments": len(rows),
        "newton_iterations": iterations,
        "iterations_per_increment": round(iterations / len(rows), 2),
        "cutbacks": sum(int(r["cutbacks"]) for r in rows),
        "work_balance": stored / work if work > 0 else None,
        "stabilization_share": float(last["stabilization_energy"]) / work if work > 0 else None,
        "time_split_s": split,
        "time_shares": {k: round(v / total, 4) for k, v in split.items()
                        if k != "total"} if total > 0 else None,
        "seconds_per_newton_iteration": round(total / iterations, 5) if iterations else None,
        "linear_solver_calls": meta.get("linear_solver_calls"),
        "peak_memory_mib": meta.get("peak_memory_mib"),
    })
json.dump(summary, open(f"bench/results/{name}.json", "w"), indent=2)
print(json.dumps(summary, indent=2))
PY
echo "results written to bench/results/${name}.json"
