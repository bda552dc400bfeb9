#!/usr/bin/env bash
# Our row in the outside speed harness's table, in one command: the INS15 EKF of MODEL.md timed
# next to SymForce, CasADi, hand Eigen and FilterPy, by the harness's own method, with the
# agreement of every output with its 40-digit reference.
#
#   tests/perf/compare.sh                 # from the workspace root
#   RUNS=5 BATCHES=201 tests/perf/compare.sh
#   NATIVE=1 tests/perf/compare.sh        # also our row built with -C target-cpu=native
#   SKIP_ANCHORS=1 tests/perf/compare.sh  # reuse the anchors of the last run, time ours again
#
# What it does, and what it installs:
# 1. copies the harness (../shared/perf, or $PERF_HARNESS) to target/perf/anchors (shared/ is
#    read-only) and runs its run.sh there. That installs Debian's libeigen3-dev if missing (as
#    root), makes a Python venv from its requirements.lock (sympy, mpmath, SymForce 0.12,
#    CasADi 3.8.2, FilterPy, from PyPI), generates and compiles the anchors with
#    g++ -O3 -march=native, and times them RUNS times as separate processes;
# 2. builds our bench (tests/benches/anchor_ins15.rs) with cargo's bench profile and runs it
#    RUNS times on the same build/inputs.txt, writing its RESULT lines into the same per-run
#    files and its one-step output into build/out/out_estimator.txt;
# 3. runs the harness's report.py over everything (median of the per-run medians; agreement
#    with the reference) and prints one table with the ratios to CasADi and SymForce, and
#    writes target/perf/compare.json:
#    {"ours": {"predict_ns", "update_ns", "step_ns", "step_chained_ns", "max_rel_error"},
#     "casadi": {…}, "symforce": {…}, "eigen_hand": {…}} (and "ours_native" with NATIVE=1).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
cd "$ROOT"
HARNESS="${PERF_HARNESS:-$ROOT/../shared/perf}"
RUNS="${RUNS:-3}"; BATCHES="${BATCHES:-101}"; BATCH_US="${BATCH_US:-2000}"
export RUNS BATCHES BATCH_US
OUT="$ROOT/target/perf"
A="$OUT/anchors"
B="$A/build"

if [ "${SKIP_ANCHORS:-0}" != 1 ] || [ ! -f "$B/inputs.txt" ]; then
  [ -f "$HARNESS/run.sh" ] || { echo "no harness at $HARNESS (set PERF_HARNESS)" >&2; exit 2; }
  rm -rf "$A"; mkdir -p "$OUT"
  cp -r "$HARNESS" "$A"; chmod -R u+w "$A"
  echo "== the anchors (harness run.sh in $A)"
  (cd "$A" && ./run.sh) > "$OUT/anchors.log" 2>&1 || { tail -20 "$OUT/anchors.log"; exit 1; }
  grep -E '^(==|!!)' "$OUT/anchors.log" || true
fi
# An anchor the harness could not build or run is named, not left out silently.
if [ -s "$B/failures.txt" ]; then echo "!! the harness reports failures:"; sed 's/^/   /' "$B/failures.txt"; fi
[ -f "$B/out_mp_reference.txt" ] || { echo "the harness wrote no reference (see $OUT/anchors.log)" >&2; exit 1; }

# The bench binary of a cargo build: its path from cargo's JSON messages.
bench_binary() {  # extra RUSTFLAGS, target dir
  RUSTFLAGS="${1}" CARGO_TARGET_DIR="$2" cargo bench -p estimator-tests --bench anchor_ins15 \
    --no-run --message-format=json 2> "$OUT/cargo_$(basename "$2").log" \
    | python3 -c 'import json,sys
for l in sys.stdin:
    m = json.loads(l)
    if m.get("reason") == "compiler-artifact" and m.get("executable") and m["target"]["name"] == "anchor_ins15":
        print(m["executable"])'
}

run_ours() {  # name, binary: RESULT lines into the per-run files, the dump as out_<name>.txt
  local name=$1 bin=$2 dir="$OUT/out-$1"
  mkdir -p "$dir"
  for i in $(seq 1 "$RUNS"); do
    "$bin" "$B/inputs.txt" "$dir" "$BATCHES" "$BATCH_US" | sed "s/^RESULT estimator /RESULT $name /" \
      >> "$B/runs/run$i.txt"
  done
  cp "$dir/out_estimator.txt" "$B/out/out_$name.txt"
}

echo "== ours (cargo bench profile)"
BIN=$(bench_binary "${RUSTFLAGS:-}" "$ROOT/target")
[ -x "$BIN" ] || { echo "cargo built no anchor_ins15 (see $OUT/cargo_target.log)" >&2; exit 1; }
# Drop the rows of an earlier run of this script from the per-run files.
for f in "$B"/runs/run*.txt; do sed -i '/^RESULT estimator/d' "$f"; done
run_ours estimator "$BIN"
if [ "${NATIVE:-0}" = 1 ]; then
  echo "== ours, -C target-cpu=native"
  NBIN=$(bench_binary "${RUSTFLAGS:-} -C target-cpu=native" "$OUT/native-target")
  run_ours estimator_native "$NBIN"
fi

"$A/.venv/bin/python" "$A/py/report.py" "$B" > "$OUT/report.md"

python3 - "$B/results.json" "$OUT/compare.json" <<'EOF'
import json, sys
res = json.load(open(sys.argv[1]))
t, agree = res["timings"], res["agreement"]
names = {"ours": "estimator", "ours_native": "estimator_native", "casadi": "casadi",
         "symforce": "symforce_full", "eigen_hand": "eigen_hand", "filterpy": "filterpy"}
out = {}
for key, n in names.items():
    if n not in t:
        continue
    e = agree.get(n, {})
    out[key] = {"predict_ns": t[n]["predict"], "update_ns": t[n]["update"], "step_ns": t[n]["step"],
                "step_chained_ns": t[n]["step_chained"],
                "max_rel_error": max(e.get("max_rel", float("nan")), e.get("elem_rel", float("nan")))}
json.dump(out, open(sys.argv[2], "w"), indent=1)
for key in ("casadi", "symforce", "eigen_hand"):
    if key not in out:
        print("!! %s did not run: no row and no ratio for it (see target/perf/report.md)" % key)
cols = ["predict_ns", "update_ns", "step_ns", "step_chained_ns"]
print("\n| implementation | predict ns | update ns | step ns | step chained ns | max rel. error vs reference |")
print("|---|---:|---:|---:|---:|---:|")
for k, v in out.items():
    print("| %s | %s | %.1e |" % (k, " | ".join("%.0f" % v[c] for c in cols), v["max_rel_error"]))
for base in ("casadi", "symforce"):
    if base not in out:
        continue
    for k in ("ours", "ours_native"):
        if k in out:
            print("\n%s ÷ %s: %s" % (k, base, ", ".join(
                "%s %.2f" % (c[:-3], out[k][c] / out[base][c]) for c in cols)))
ok = all(v["max_rel_error"] < 1e-9 for k, v in out.items() if k.startswith("ours"))
print("\nours agree with the 40-digit reference to 1e-9 elementwise: %s" % ("yes" if ok else "NO"))
sys.exit(0 if ok else 1)
EOF
echo "(target/perf/compare.json; the harness's full report: target/perf/report.md)"
