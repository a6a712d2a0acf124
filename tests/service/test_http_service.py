#!/usr/bin/python3
"""The HTTP service (`pbvr serve --http`, docs/service.md) under load, on loopback only.

Usage: test_http_service.py PBVR MPIEXEC RANKS SOURCE_DIR

A generated mesh (scripts/make-test-mesh.py) is served on RANKS ranks. Every good request's image
must be byte-equal to the stdin `pbvr serve`'s file for the same request (an independent path:
files written by the other service); every bad request must get its status (400 with the key at
fault, 413, 404, 401-free loopback) and the service must keep serving. 200 sequential requests, then
8 concurrent clients, bad requests of every kind mixed in; rank RSS printed after warm-up and at the
end (must stay within 32 MiB: a leak of one 128x128 frame per request would add 200 x 64 KiB x
copies); a burst beyond the queue gets 503; a stream cancelled by its client's newer request stops
early; SIGTERM to rank 0 ends every rank with exit 0.
"""
import http.client, json, os, random, shutil, signal, subprocess, sys, tempfile, threading, time

PBVR, MPIEXEC, RANKS, SOURCE = sys.argv[1], sys.argv[2], int(sys.argv[3]), sys.argv[4]
# An Open MPI session directory of this test's own (main removes it): processes of concurrent tests
# sharing /tmp/ompi.HOST.UID race on creating and removing it.
SESSION_DIR = tempfile.mkdtemp(prefix="pbvr-ompi-", dir=os.environ.get("OMPI_MCA_orte_tmpdir_base"))
ENV = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1",
           OMPI_MCA_rmaps_base_oversubscribe="1", OMPI_MCA_mpi_yield_when_idle="1",
           OMPI_MCA_orte_tmpdir_base=SESSION_DIR)
failures = []


def check(cond, what):
    if not cond:
        failures.append(what)
        print("FAIL:", what, flush=True)


def launch(args, **kw):
    return subprocess.Popen([MPIEXEC, "--oversubscribe", "--bind-to", "none", "-np", str(RANKS), PBVR] + args,
                            env=ENV, **kw)


def rank_pids(root):
    """pbvr processes below `root` (mpirun's children)."""
    out, todo = [], [root]
    while todo:
        p = todo.pop()
        try:
            kids = open(f"/proc/{p}/task/{p}/children").read().split()
        except OSError:
            continue
        for k in map(int, kids):
            try:
                if os.path.basename(os.readlink(f"/proc/{k}/exe")) == "pbvr":
                    out.append(k)
            except OSError:
                pass
            todo.append(k)
    return sorted(out)


def rss_mib(pid):
    for line in open(f"/proc/{pid}/status"):
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    return 0


class Service:
    def __init__(self, scene, extra=(), token=None):
        self.auth = {"Authorization": "Bearer " + token} if token else {}
        self.proc = launch(["serve", scene, "--http", "127.0.0.1:0"] + list(extra), stdout=subprocess.PIPE, text=True)
        line = self.proc.stdout.readline()
        ready = json.loads(line)
        self.port = int(ready["url"].rstrip("/").rsplit(":", 1)[1])

    def call(self, method, path, body=None, headers=None, timeout=120):
        c = http.client.HTTPConnection("127.0.0.1", self.port, timeout=timeout)
        c.request(method, path, body=body, headers=dict(self.auth, **(headers or {})))
        r = c.getresponse()
        data = r.read()
        c.close()
        return r.status, dict(r.getheaders()), data


def main():
    tmp = tempfile.mkdtemp(prefix="pbvr-http-")
    try:
        run(tmp)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
        shutil.rmtree(SESSION_DIR, ignore_errors=True)
    if failures:
        print(f"{len(failures)} failure(s)")
        sys.exit(1)
    print("all checks passed")


def run(tmp):
    subprocess.run(["/usr/bin/python3", os.path.join(SOURCE, "scripts/make-test-mesh.py"),
                    os.path.join(tmp, "blobs.vtu"), "10"], check=True, stdout=subprocess.DEVNULL)
    scene = json.load(open(os.path.join(SOURCE, "scenes/generated_blobs.json")))
    scene["mesh"] = "blobs.vtu"
    scene["image"]["width"] = scene["image"]["height"] = 96
    scene["render"]["passes"] = 12
    scene_path = os.path.join(tmp, "scene.json")
    json.dump(scene, open(scene_path, "w"))

    # The good requests.
    good = [
        ({}, "png"),
        ({"render": {"seed": 7, "passes": 9}}, "png"),
        ({"camera": {"position": [1.9, 0.4, 0.8], "focal_point": [0, 0, 0], "view_up": [0, 0, 1]}}, "png"),
        ({"transfer_function": dict(scene["transfer_function"], Points=[0, 0, 0.5, 0, 0.5, 0.4, 0.5, 0, 1, 0.9, 0.5, 0])}, "exr"),
        ({"render": {"passes": 5}, "first_pass": 3}, "exr"),
    ]
    bad = [  # body, expected status, expected key
        ("{bad json", 400, ""),
        ("[1, 2]", 400, ""),
        (json.dumps({"render": {"passes": 0}}), 400, "render.passes"),
        (json.dumps({"render": {"seed": -1}}), 400, "render.seed"),
        (json.dumps({"render": {"nope": 1}}), 400, "render.nope"),
        (json.dumps({"colour": 1}), 400, "colour"),
        (json.dumps({"mesh": "/etc/passwd"}), 400, "mesh"),
        (json.dumps({"field": "other"}), 400, "field"),
        (json.dumps({"output": os.path.join(tmp, "x.png")}), 400, "output"),
        (json.dumps({"image": {"width": 10}}), 400, "image"),
        (json.dumps({"transfer_function": {"preset": "/etc/passwd"}}), 400, "transfer_function.preset"),
        (json.dumps({"format": "gif"}), 400, "format"),
        (json.dumps({"camera": {"position": [0, 0]}}), 400, "camera"),
        ("x" * ((1 << 20) + 1), 413, None),
    ]

    svc = Service(scene_path)
    pids = rank_pids(svc.proc.pid)
    check(len(pids) == RANKS, f"{len(pids)} pbvr processes under mpirun, expected {RANKS}")
    status, _, body = svc.call("GET", "/health")
    check(status == 200 and json.loads(body) == {"ok": True}, "/health")
    status, _, body = svc.call("GET", "/info")
    info = json.loads(body)
    check(status == 200 and info["ranks"] == RANKS and info["mesh"]["cells"] == 6 * 10 ** 3, f"/info {body[:200]}")
    status, _, body = svc.call("GET", "/histogram")
    check(status == 200 and sum(json.loads(body)["counts"]) > 0, "/histogram")
    check(svc.call("GET", "/nothing")[0] == 404, "unknown path: 404")
    check(svc.call("GET", "/")[0] == 200, "viewer page")

    rendered = []  # (frame number, good request, image bytes)

    def one(k, rnd):
        """Request k: good or bad; returns a failure message or None."""
        if rnd.random() < 0.4:
            body, want, key = bad[rnd.randrange(len(bad))]
            status, _, data = svc.call("POST", "/render", body)
            if status != want:
                return f"bad request {body[:60]!r}: status {status}, expected {want}"
            if key is not None and json.loads(data).get("key") != key:
                return f"bad request {body[:60]!r}: key {json.loads(data).get('key')!r}, expected {key!r}"
            return None
        i = rnd.randrange(len(good))
        req, fmt = good[i]
        status, headers, data = svc.call("POST", "/render", json.dumps(dict(req, format=fmt)))
        if status != 200:
            return f"good request {i}: status {status} {data[:200]!r}"
        rendered.append((json.loads(headers["X-Pbvr-Timings"])["frame"], i, data))
        return None

    rnd = random.Random(int(time.time()))
    rss = {}
    for k in range(200):
        err = one(k, rnd)
        check(err is None, f"sequential {k}: {err}")
        if k == 39:
            rss["warm"] = [rss_mib(p) for p in pids]
    rss["after 200"] = [rss_mib(p) for p in pids]

    # The JSON variant, and JPEG.
    status, _, data = svc.call("POST", "/render", json.dumps({"format": "jpg"}), {"Accept": "application/json"})
    j = json.loads(data)
    import base64
    check(status == 200 and base64.b64decode(j["image"])[:2] == b"\xff\xd8" and j["timings"]["passes"] == 12,
          "JSON variant with a JPEG")
    jpeg_frame = j["timings"]["frame"]

    errors = []
    def client(c):
        r = random.Random(c * 7919 + int(time.time()))
        for k in range(12):
            e = one(k, r)
            if e:
                errors.append(f"client {c}: {e}")
    threads = [threading.Thread(target=client, args=(c,)) for c in range(8)]
    for t in threads: t.start()
    for t in threads: t.join()
    for e in errors: check(False, e)
    rss["after 8 x 12 concurrent"] = [rss_mib(p) for p in pids]

    # The stdin serve renders the same frames in the service's order (a session's frames may
    # depend on the frames before them): every image must be byte-equal to its file.
    rendered.sort()
    frames = [f for f, _, _ in rendered]
    extra = {jpeg_frame}
    check(sorted(frames + list(extra)) == list(range(1, len(frames) + len(extra) + 1)),
          f"frame numbers 1..{len(frames) + len(extra)} once each")
    order = {f: (i, data) for f, i, data in rendered}
    lines = []
    for f in range(1, len(frames) + len(extra) + 1):
        if f in order:
            i = order[f][0]
            lines.append(json.dumps(dict(good[i][0], output=os.path.join(tmp, f"frame{f}.{good[i][1]}"))))
        else:  # the JPEG one: rendered again as a PNG, not compared
            lines.append(json.dumps({"output": os.path.join(tmp, f"frame{f}.png")}))
    replay = launch(["serve", scene_path], stdin=subprocess.PIPE, stdout=subprocess.DEVNULL, text=True)
    replay.communicate("\n".join(lines) + "\n", timeout=600)
    check(replay.returncode == 0, f"stdin serve replay exit {replay.returncode}")
    differ = [f for f, i, data in rendered if open(os.path.join(tmp, f"frame{f}.{good[i][1]}"), "rb").read() != data]
    check(not differ, f"{len(differ)} of {len(rendered)} images differ from the stdin serve's: frames {differ[:10]}")
    print(f"{len(rendered)} good frames byte-equal to the stdin serve's ({len(rendered) - len(differ)} equal)", flush=True)
    for when, v in rss.items():
        print(f"RSS MiB per rank {when}: " + ", ".join(f"{x:.1f}" for x in v), flush=True)
    for a, b in zip(rss["warm"], rss["after 8 x 12 concurrent"]):
        check(b - a < 32, f"RSS grew {b - a:.1f} MiB after warm-up")

    # A stream cancelled by its client's newer request: the first stops early (or never starts).
    def stream(client, passes, out, started=None):
        c = http.client.HTTPConnection("127.0.0.1", svc.port, timeout=300)
        c.request("POST", f"/stream?client={client}", json.dumps({"render": {"passes": passes}}))
        r = c.getresponse()
        for line in r:  # events as they come: the first one tells the caller the frame is running
            if line.startswith(b"data: "):
                out.append(json.loads(line[6:]))
                if started is not None:
                    started.set()
    first, second = [], []
    running = threading.Event()
    long_passes = 1 << 16  # far more than the time to cancel it takes, within the work budget
    t1 = threading.Thread(target=stream, args=("c1", long_passes, first, running))
    t1.start()
    check(running.wait(120), "the first stream sent a running average")
    stream("c1", 12, second)
    t1.join()
    check(first and first[-1]["final"] and first[-1]["cancelled"] and first[-1]["passes"] < long_passes,
          f"the first stream was cancelled: {first[-1] if first else None}")
    check(second and second[-1]["final"] and not second[-1]["cancelled"] and second[-1]["passes"] == 12,
          "the newer stream converged")
    # Its final image is the frame /render gives.
    import base64
    final = base64.b64decode(second[-1]["image"].split(",", 1)[1])
    status, _, direct = svc.call("POST", "/render", "{}")
    check(final == direct, "the stream's final PNG equals /render's for the same request")
    print(f"stream: cancelled after {first[-1]['passes']} of {long_passes} passes; newer one: {len(second)} events", flush=True)

    check(svc.call("GET", "/health")[0] == 200, "still answering after the load")
    os.kill(pids[0], signal.SIGTERM)
    rc = svc.proc.wait(timeout=120)
    check(rc == 0, f"SIGTERM to rank 0: mpirun exit {rc}")
    for p in pids:
        check(not os.path.exists(f"/proc/{p}") or open(f"/proc/{p}/stat").read().split()[2] == "Z", f"rank pid {p} ended")

    # Off loopback a token is required: refused before anything is read (exit 2, one line).
    off = launch(["serve", scene_path, "--http", "0.0.0.0:0"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    out, err = off.communicate(timeout=120)
    check(off.returncode == 2 and "--token" in err, f"0.0.0.0 without --token: exit {off.returncode}, {err.strip()[:200]}")

    # With a token (here on loopback): 401 without it or with a wrong one, the viewer's files free.
    token = "t0k3n-" + os.urandom(12).hex()
    with open(os.path.join(tmp, "token"), "w") as f:
        f.write(token + "\n")
    # A burst beyond the queue (2 waiting at most): 503s, and the service goes on.
    svc = Service(scene_path, ["--queue", "2", "--token", os.path.join(tmp, "token")], token=token)
    saved = svc.auth
    svc.auth = {}
    check(svc.call("GET", "/health")[0] == 401, "no token: 401")
    check(svc.call("POST", "/render", "{}", {"Authorization": "Bearer " + token[:-1] + "x"})[0] == 401, "wrong token: 401")
    check(svc.call("GET", "/")[0] == 200, "the viewer page needs no token")
    svc.auth = saved
    check(svc.call("GET", "/health")[0] == 200, "the token: 200")
    statuses = []
    def slow(k):
        statuses.append(svc.call("POST", "/render", json.dumps({"render": {"passes": 400}}))[0])
    threads = [threading.Thread(target=slow, args=(k,)) for k in range(8)]
    for t in threads: t.start()
    for t in threads: t.join()
    check(statuses.count(503) > 0 and statuses.count(200) >= 1 and set(statuses) <= {200, 503},
          f"burst of 8 over a queue of 2: {sorted(statuses)}")
    print(f"burst: {statuses.count(200)} x 200, {statuses.count(503)} x 503", flush=True)
    check(svc.call("POST", "/render", "{}")[0] == 200, "serving after the burst")
    pids = rank_pids(svc.proc.pid)
    os.kill(pids[0], signal.SIGTERM)
    check(svc.proc.wait(timeout=120) == 0, "second service: SIGTERM exit 0")


main()
