#!/usr/bin/env bash
# Fixed cost of a steady `pbvr serve` frame (issue 21, item 2): per stage, the seconds a frame spends
# besides generate+project, median over the frames after the first, for a fixed camera (the repeat
# an interactive client or a progressive refinement sends) and for an orbit (10 degrees per frame).
# Usage: scripts/bench-frame-cost.sh [--out DIR] [SCENE]
# env: PBVR (binary, build/pbvr), NP (2), PASSES (16), FRAMES (8), SIZE (512), ROUNDS (1), OPACITY
# (empty: the scene's render.opacity, "auto" by default, whose orbit frames each pay the view's
# opacity stage; "passes" measures as docs/performance.md's tables were, before "auto")
# Results (frame-cost.csv, serve logs) go to DIR, else $PBVR_RESULTS/bench-frame-cost, else
# build/results/bench-frame-cost (scripts/results-dir.sh).
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/results-dir.sh" bench-frame-cost "$@"; set -- ${pbvr_args[@]+"${pbvr_args[@]}"}
cd "$(dirname "${BASH_SOURCE[0]}")/.."
SCENE=${1:-scenes/lox_post_tet.json}; NP=${NP:-2}; PASSES=${PASSES:-16}; FRAMES=${FRAMES:-8}
SIZE=${SIZE:-512}; PBVR=${PBVR:-build/pbvr}; OUT=$RESULTS; ROUNDS=${ROUNDS:-1}
source scripts/mpi-env.sh "$NP"
bash scripts/warm-kernels.sh "$NP" >/dev/null
name=$(basename "$SCENE" .json)
csv="$OUT/frame-cost.csv"
[ -f "$csv" ] || echo "scene,binary,motion,round,passes,frame_s,generate_project_s,plan_s,fixed_s,setup_s,composite_s,average_s,gather_s,write_s,other_s" > "$csv"
for round in $(seq "$ROUNDS"); do
  for motion in fixed orbit; do
    req="$OUT/${name}_${motion}.jsonl"
    /usr/bin/python3 - "$SCENE" "$PASSES" "$FRAMES" "$OUT" "$motion" "$SIZE" "${OPACITY:-}" > "$req" <<'PY'
import json, math, sys
s = json.load(open(sys.argv[1])); passes, frames, out, motion, size = int(sys.argv[2]), int(sys.argv[3]), sys.argv[4], sys.argv[5], int(sys.argv[6])
cam, given = s.get("camera"), ({"opacity": sys.argv[7]} if sys.argv[7] else {})
for f in range(frames):
    r = {"output": f"{out}/frame_{motion}_{f % 2}.png", "render": {"passes": passes, **given}}
    if cam:
        p, c, a = cam["position"], cam["focal_point"], math.radians(10 * f if motion == "orbit" else 0)
        dx, dy = p[0] - c[0], p[1] - c[1]
        r["camera"] = dict(cam, position=[c[0] + dx * math.cos(a) - dy * math.sin(a),
                                          c[1] + dx * math.sin(a) + dy * math.cos(a), p[2]])
    print(json.dumps(r))
PY
    log="$OUT/${name}_${motion}_r${round}.jsonl"
    mpirun --bind-to none -np "$NP" "$PBVR" serve "$SCENE" < "$req" > "$log" 2>/dev/null
    /usr/bin/python3 - "$log" "$name" "$PBVR" "$motion" "$round" "$PASSES" >> "$csv" <<'PY'
import json, statistics, sys
frames = [json.loads(l) for l in open(sys.argv[1])][2:]  # skip the ready line and the first frame
med = lambda f: statistics.median(f(t) for t in frames)
st = lambda k: (lambda t: t["stages_seconds"].get(k, {"max": 0.0})["max"])
frame, gen, plan = med(lambda t: t["frame_seconds"]), med(st("generate+project")), med(st("plan"))
named = [med(st(k)) for k in ("setup", "composite", "average", "gather", "write")]
fixed = frame - gen + plan  # everything but the particle kernel: the plan counts as fixed cost
other = fixed - plan - sum(named)
row = [frame, gen - plan, plan, fixed] + named + [other]
print(",".join([sys.argv[2], sys.argv[3], sys.argv[4], sys.argv[5], sys.argv[6]] + [f"{v:.4f}" for v in row]))
PY
    tail -1 "$csv"
  done
done
