#!/usr/bin/env bash
# Every entry point's output of two source trees, compared: the same inputs must give the same
# bytes (after the wall-clock fields are taken out). For a change meant to alter no behaviour
# (a move, a rename, a dedupe), run it on the commit before and after:
#
#   scripts/compare_outputs.sh TREE_A TREE_B [OUT_DIR]
#
# TREE_A and TREE_B are two checkouts (e.g. `git worktree add --detach ../base BASE`), each
# built into its own target directory (`cargo build --release --workspace --all-targets`; the
# script runs that command in each tree first, which does nothing when it is up to date). What
# runs, from the tree's root, with the same relative arguments in both trees:
#   - `dpcs run FILE --json --mcap OUT.mcap --progress none` for every file in examples/scenarios/
#     (the exit code too: a file that is not a scenario fails alike in both), and the MCAP log's
#     header, schemas, channels, messages (topic, sequence, log and publish time — simulated
#     time — and the JSON payload) and metadata;
#   - `dpcs sweep FILE --json` for every examples/sweeps/*.toml;
#   - `dpcs assess examples/scenarios/assess.toml --json`,
#     `dpcs design examples/scenarios/controlled.toml --json`,
#     `dpcs report FILE --json` for every scenario, `dpcs validate en50318 --json`;
#   - the examples `paper` (about 140 s), `double_pantograph`, `en50318`, `design_controllers` and
#     `estimator`, each with `--json`, and `delay_bounds --box nominal --json` (the Wirtinger
#     LMIs beside the Jensen ones).
# Stripped before the diff, and only these: JSON keys that are wall-clock measurements (wall_s,
# solve_s, control_s, build_s, loop_wall_s, solver_time_s, real_time_factor, control_cost_pct …,
# listed in normalise.py below), and text lines naming a wall time. Everything else — every
# statistic, state, gain and message — must be equal to the byte. Exit status 0 when identical,
# 1 otherwise.
# COMPARE_REUSE_A=1 reuses the first tree's outputs of an earlier call with the same OUT_DIR;
# COMPARE_NO_BUILD=1 runs the trees' binaries as they are built.
set -euo pipefail

if [ $# -lt 2 ]; then
  sed -n '2,29p' "$0" | sed 's/^# \{0,1\}//'
  exit 2
fi
A=$(cd "$1" && pwd)
B=$(cd "$2" && pwd)
OUT=${3:-$(mktemp -d /tmp/compare_outputs.XXXXXX)}
mkdir -p "$OUT"
OUT=$(cd "$OUT" && pwd)
export OPENBLAS_NUM_THREADS=1

NORMALISE="$OUT/normalise.py"
cat >"$NORMALISE" <<'EOF'
"""Normalises one output file in place: JSON without wall-clock keys (sorted nowhere: the order
of keys is part of the output), text without wall-time lines; an MCAP log dumped as JSON lines."""
import json, re, sys

TIMING_KEYS = {
    "wall_s", "solve_s", "control_s", "real_time_factor", "control_cost_pct", "rtf",
    "elapsed_s", "wall_time_s", "total_wall_s", "design_s", "step_us", "us_per_step",
    "build_s", "loop_wall_s", "solver_time_s",
}
TIMING_LINE = re.compile(r"wall|elapsed|RTF|real[- ]time|solved in|µs|\bus/step", re.I)


def strip(v):
    if isinstance(v, dict):
        return {k: strip(x) for k, x in v.items() if k not in TIMING_KEYS}
    if isinstance(v, list):
        return [strip(x) for x in v]
    return v


def text(path):
    raw = open(path, encoding="utf-8", errors="replace").read()
    try:
        doc = json.loads(raw)
    except ValueError:
        docs = []
        for line in raw.splitlines():
            try:
                docs.append(json.dumps(strip(json.loads(line))))
            except ValueError:
                if not TIMING_LINE.search(line):
                    docs.append(line)
        return "\n".join(docs) + "\n"
    return json.dumps(strip(doc), indent=1) + "\n"


def mcap_dump(path):
    from mcap.reader import make_reader

    out = []
    with open(path, "rb") as f:
        r = make_reader(f)
        h = r.get_header()
        out.append(json.dumps({"header": [h.profile, h.library]}))
        summary = r.get_summary()
        if summary is not None:
            for sid, s in sorted(summary.schemas.items()):
                out.append(json.dumps({"schema": [sid, s.name, s.encoding, s.data.decode()]}))
            for cid, c in sorted(summary.channels.items()):
                out.append(json.dumps({"channel": [cid, c.topic, c.schema_id, c.message_encoding, c.metadata]}))
        for schema, channel, m in r.iter_messages(log_time_order=False):
            payload = strip(json.loads(m.data))
            out.append(json.dumps({"msg": [channel.topic, m.sequence, m.log_time, m.publish_time, payload]}))
        for md in r.iter_metadata():
            meta = {}
            for k, v in md.metadata.items():
                try:
                    meta[k] = strip(json.loads(v))
                except ValueError:
                    meta[k] = v
            out.append(json.dumps({"metadata": [md.name, meta]}))
    return "\n".join(out) + "\n"


for path in sys.argv[1:]:
    body = mcap_dump(path) if path.endswith(".mcap") else text(path)
    dest = path + ".txt" if path.endswith(".mcap") else path
    open(dest, "w", encoding="utf-8").write(body)
EOF

# run TREE NAME CMD...: CMD's stdout and exit code under $OUT/<side>/NAME (cwd: the tree).
run() {
  local tree=$1 name=$2
  shift 2
  local code=0
  (cd "$tree" && "$@") >"$SIDE/$name.out" 2>"$SIDE/$name.err" || code=$?
  echo "$code" >"$SIDE/$name.code"
}

outputs() {
  local tree=$1
  SIDE=$2
  rm -rf "$SIDE" "$OUT/scratch"
  mkdir -p "$SIDE" "$OUT/scratch"
  if [ "${COMPARE_NO_BUILD:-0}" != 1 ]; then
    echo "== $tree: build" >&2
    (cd "$tree" && cargo build --release --workspace --all-targets) >"$SIDE/build.log" 2>&1
  fi
  local dpcs="$tree/target/release/dpcs" ex="$tree/target/release/examples"
  for f in $(cd "$tree" && ls examples/scenarios/*); do
    local n
    n=$(basename "$f")
    echo "== $tree: dpcs run $f" >&2
    # The same log path in both trees (the report names it), then kept beside the report.
    run "$tree" "run-$n" "$dpcs" run "$f" --json --mcap "$OUT/scratch/run.mcap" --progress none
    if [ -f "$OUT/scratch/run.mcap" ]; then mv "$OUT/scratch/run.mcap" "$SIDE/run-$n.mcap"; fi
    if [ -f "$OUT/scratch/run.partial.mcap" ]; then mv "$OUT/scratch/run.partial.mcap" "$SIDE/run-$n.partial.mcap"; fi
    run "$tree" "report-$n" "$dpcs" report "$f" --json
  done
  for f in $(cd "$tree" && ls examples/sweeps/*.toml); do
    echo "== $tree: dpcs sweep $f" >&2
    run "$tree" "sweep-$(basename "$f")" "$dpcs" sweep "$f" --json
  done
  echo "== $tree: dpcs assess, design, validate" >&2
  run "$tree" assess "$dpcs" assess examples/scenarios/assess.toml --json
  run "$tree" design "$dpcs" design examples/scenarios/controlled.toml --json
  run "$tree" validate "$dpcs" validate en50318 --json
  for e in double_pantograph en50318 design_controllers estimator paper; do
    echo "== $tree: example $e" >&2
    run "$tree" "example-$e" "$ex/$e" --json
  done
  # The Wirtinger LMIs (II and III) beside the Jensen ones, on the nominal collector.
  echo "== $tree: example delay_bounds" >&2
  run "$tree" example-delay_bounds "$ex/delay_bounds" --box nominal --json
  (shopt -s nullglob && python3 "$NORMALISE" "$SIDE"/*.out "$SIDE"/*.mcap)
  touch "$SIDE/.complete"
}

# COMPARE_REUSE_A=1 keeps a complete $OUT/a from an earlier call (the base side of a series of
# comparisons against one base).
if [ "${COMPARE_REUSE_A:-0}" = 1 ] && [ -f "$OUT/a/.complete" ]; then
  echo "== reusing $OUT/a" >&2
  # Normalising is idempotent: a key added to the list since is stripped from the kept side too.
  (shopt -s nullglob && python3 "$NORMALISE" "$OUT/a"/*.out)
else
  outputs "$A" "$OUT/a"
fi
outputs "$B" "$OUT/b"

compared=$(cd "$OUT/a" && ls -- *.out *.code *.mcap.txt 2>/dev/null | wc -l)
if diff -r -x '*.err' -x '*.mcap' -x build.log -x .complete "$OUT/a" "$OUT/b" >"$OUT/diff.txt"; then
  echo "identical: $compared outputs (stdout, exit codes, MCAP dumps) of $A and $B; in $OUT"
  exit 0
fi
echo "DIFFERENT: see $OUT/diff.txt (first lines below)"
head -40 "$OUT/diff.txt"
exit 1
