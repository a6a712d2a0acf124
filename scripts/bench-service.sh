#!/usr/bin/env bash
# The HTTP service's latency (issue 23): one 49-pass 512^2 frame of scenes/lox_post_tet.json on NP
# ranks, seen by a client, in alternating rounds (ROUNDS) of FRAMES frames each:
#   stdin        `pbvr serve` (JSON line in, PNG written, answer line out): request to answer
#   http-render  POST /render (PNG in the response): request to the last byte
#   http-stream  POST /stream: request to the first progressive image, and to the final image
# Each frame changes the seed so no two frames are alike. -> service.csv (mode, round, frame,
# first_image_s, final_s, server frame_seconds, encode seconds) and medians per mode (the first
# frame of each round apart); the service's overhead: the median http-render minus the median
# stdin, and per frame the client's wait beyond the server's own frame time.
#
#   scripts/bench-service.sh [--out DIR]   env: NP (2), FRAMES (6), ROUNDS (2), SCENE
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/results-dir.sh" bench-service "$@"; set -- ${pbvr_args[@]+"${pbvr_args[@]}"}
cd "$(dirname "${BASH_SOURCE[0]}")/.."
NP=${NP:-2}; FRAMES=${FRAMES:-6}; ROUNDS=${ROUNDS:-2}; SCENE=${SCENE:-scenes/lox_post_tet.json}
source scripts/mpi-env.sh "$NP"
[ -x build/pbvr ] || { echo "bench-service: build first (cmake --build build --target pbvr)" >&2; exit 2; }
python3 - "$NP" "$FRAMES" "$ROUNDS" "$SCENE" "$RESULTS" <<'PY'
import http.client, json, os, statistics, subprocess, sys, time
np_, frames, rounds, scene, out = int(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3]), sys.argv[4], sys.argv[5]
mpi = ["mpirun", "--bind-to", "none", "-np", str(np_), "build/pbvr", "serve", scene]
rows = []

def request(k):
    return {"render": {"passes": 49, "seed": 1000 + k}}

def stdin_round(r):
    p = subprocess.Popen(mpi, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    json.loads(p.stdout.readline())  # ready
    for k in range(frames):
        t0 = time.perf_counter()
        p.stdin.write(json.dumps(dict(request(k), output=os.path.join(out, "stdin.png"))) + "\n")
        p.stdin.flush()
        a = json.loads(p.stdout.readline())
        t = time.perf_counter() - t0
        rows.append(("stdin", r, k, "", t, a["frame_seconds"], 0.0))
    p.stdin.close()
    p.wait()

def http_round(r):
    p = subprocess.Popen(mpi + ["--http", "127.0.0.1:0"], stdout=subprocess.PIPE, text=True)
    port = int(json.loads(p.stdout.readline())["url"].rstrip("/").rsplit(":", 1)[1])
    c = http.client.HTTPConnection("127.0.0.1", port)
    for k in range(frames):
        t0 = time.perf_counter()
        c.request("POST", "/render", json.dumps(request(k)))
        resp = c.getresponse()
        resp.read()
        t = time.perf_counter() - t0
        timings = json.loads(resp.getheader("X-Pbvr-Timings"))
        rows.append(("http-render", r, k, "", t, timings["frame_seconds"], timings["encode_seconds"]))
    for k in range(frames):
        t0 = time.perf_counter()
        c.request("POST", "/stream", json.dumps(request(k)))
        resp = c.getresponse()
        first, buf = None, b""
        while True:
            chunk = resp.read1(65536)
            if not chunk:
                break
            buf += chunk
            if first is None and b"\n\n" in buf:
                first = time.perf_counter() - t0
        t = time.perf_counter() - t0
        last = json.loads([l for l in buf.decode().split("\n") if l.startswith("data: ")][-1][6:])
        rows.append(("http-stream", r, k, first, t, last["timings"]["frame_seconds"], 0.0))
    c.close()
    os.kill(p.pid, 15)  # ends the job (Open MPI 4.1 mpirun aborts it; its exit status is not looked at)
    p.wait()

for r in range(rounds):
    stdin_round(r)
    http_round(r)
with open(os.path.join(out, "service.csv"), "w") as f:
    f.write("mode,round,frame,first_image_s,final_s,server_frame_seconds,server_encode_seconds\n")
    for row in rows:
        f.write(",".join(str(x) for x in row) + "\n")
med = {}
for mode in ("stdin", "http-render", "http-stream"):
    sel = [row for row in rows if row[0] == mode and row[2] > 0]  # the first frame of a round apart
    med[mode] = statistics.median(row[4] for row in sel)
    first = [row[3] for row in sel if row[3] != ""]
    print(f"{mode:12s} final {med[mode] * 1000:7.1f} ms" + (f"  first image {statistics.median(first) * 1000:7.1f} ms" if first else "") +
          f"  server frame {statistics.median(row[5] for row in sel) * 1000:7.1f} ms  (median of {len(sel)})")
print(f"overhead of the service (median http-render - median stdin): {(med['http-render'] - med['stdin']) * 1000:.1f} ms")
# Per frame, what the client waits beyond the server's frame (stdin: its frame_seconds include the
# PNG write; http: beyond frame and PNG encoding): the transport, the queue and the broadcast.
for mode in ("stdin", "http-render"):
    sel = [row for row in rows if row[0] == mode and row[2] > 0]
    print(f"{mode:12s} client wait beyond the server's frame (+ encode): "
          f"{statistics.median(row[4] - row[5] - row[6] for row in sel) * 1000:.1f} ms, "
          f"encode {statistics.median(row[6] for row in sel) * 1000:.1f} ms")
PY
echo "bench-service: $RESULTS/service.csv"
