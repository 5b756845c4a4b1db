#!/usr/bin/env bash
# How the cost grows with the sample (docs/performance.md, "Scale"): the paper's material
# (examples/compression.yaml: radius 0.015, phi0 2%, crimp [0, 90] degrees, friction 0.2) in
# cubic boxes of side L, so that the number of fibres grows (about 47 fibres for L = 1, 200
# for L = 2.05, 1000 for L = 4.9). Each sample is compressed for INCREMENTS increments of the
# 90% test (the same strain path for every box), on THREADS threads. The summary per box
# (fibres, elements, unknowns, strain reached, Newton iterations, seconds per Newton iteration,
# the time split and its shares, peak memory) and the log-log slopes of the seconds per Newton
# iteration against fibres and against unknowns go to bench/results/scaling_<LINEAR>.json.
#
#   BOXES="1 2.05 4.9" INCREMENTS=10 THREADS=1 LINEAR=auto bench/run_scaling.sh
#
# LINEAR is loading.linear_solver (auto, symmetric_part, direct, iterative); the runs go to
# bench/results/scaling_<LINEAR>_L<L>. LIMIT (seconds, default 3600) stops a run that takes
# longer (killed: the summary then says so and leaves its timings out).
#
# Run it on an otherwise idle machine; the 1000-fibre box needs about 4 GiB (the direct solver
# that `auto` takes there since session 37) and one to two minutes
# per increment.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

boxes=${BOXES:-"1 2.05 4.9"}
increments=${INCREMENTS:-10}
threads=${THREADS:-1}
linear=${LINEAR:-auto}
limit=${LIMIT:-3600}
cores=$(nproc 2>/dev/null || echo 2)
cmake --preset release
cmake --build build/release -j"$cores" --target entangle
mkdir -p bench/results
runs=()
for L in $boxes; do
  out="bench/results/scaling_${linear}_L${L}"
  rm -rf "$out"
  timeout -s KILL "$limit" build/release/apps/entangle/entangle run examples/compression.yaml \
    -o "$out" -q --threads "$threads" --set "sample.box=[$L,$L,$L]" \
    --set loading.linear_solver="$linear" --set output.every=1000000 \
    --set checkpoint.every=0 --stop-after "$increments" || true
  runs+=("$out:$L")
done
/usr/bin/python3 - "$increments" "$threads" "$linear" "$limit" "${runs[@]}" <<'PY'
import csv, json, os, platform, sys
import numpy as np
increments, threads, linear, limit = int(sys.argv[1]), int(sys.argv[2]), sys.argv[3], sys.argv[4]
summary = {"case": "examples/compression.yaml, sample.box = [L, L, L]",
           "increments_asked": increments, "threads": threads, "linear_solver": linear,
           "machine": platform.processor() or platform.machine(), "runs": []}
for spec in sys.argv[5:]:
    folder, L = spec.rsplit(":", 1)
    if not os.path.exists(f"{folder}/metadata.json"):
        stats = json.load(open(f"{folder}/sample_stats.json"))
        summary["runs"].append({"box": float(L), "fibres": stats.get("fibres"),
                                "elements": stats.get("elements"),
                                "message": f"killed after LIMIT = {limit} s"})
        continue
    meta = json.load(open(f"{folder}/metadata.json"))
    rows = list(csv.DictReader(open(f"{folder}/history.csv")))
    timings = list(csv.DictReader(open(f"{folder}/timings.csv")))
    # the first increment also holds the set-up (symbolic analysis of the first pattern)
    steady = timings[1:] if len(timings) > 1 else timings
    its = sum(int(t["newton_iterations"]) for t in steady)
    parts = [k for k in steady[0] if k not in ("increment", "newton_iterations", "total",
                                               "peak_memory_mib")]
    split = {k: sum(float(t[k]) for t in steady) for k in parts}
    total = sum(float(t["total"]) for t in steady)
    summary["runs"].append({
        "box": float(L), "fibres": meta.get("fibres"), "elements": meta.get("elements"),
        "unknowns": meta.get("unknowns"), "free_unknowns": meta.get("free_unknowns"),
        "increments": len(rows), "strain_reached": float(rows[-1]["strain"]) if rows else 0.0,
        "newton_iterations": sum(int(r["newton_iterations"]) for r in rows),
        "active_contacts_end": int(float(rows[-1]["active_contacts"])) if rows else 0,
        "wall_s": meta.get("wall_time_s"),
        "measured_increments": len(steady), "measured_newton_iterations": its,
        "seconds_per_newton_iteration": total / its if its else None,
        "time_shares": {k: round(v / total, 4) for k, v in split.items()} if total else None,
        "peak_memory_mib": meta.get("peak_memory_mib"),
        "linear_solver": meta.get("linear_solver"),
        "linear_solver_calls": meta.get("linear_solver_calls"),
        "message": meta.get("message"),
    })
ok = [r for r in summary["runs"] if r.get("seconds_per_newton_iteration")]
for key in ("fibres", "unknowns"):
    if len(ok) >= 2:
        x = np.log([r[key] for r in ok])
        y = np.log([r["seconds_per_newton_iteration"] for r in ok])
        summary[f"slope_against_{key}"] = round(float(np.polyfit(x, y, 1)[0]), 3)
json.dump(summary, open(f"bench/results/scaling_{linear}.json", "w"), indent=2)
print(json.dumps(summary, indent=2))
PY
echo "results written to bench/results/scaling_${linear}.json"
