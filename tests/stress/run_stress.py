#!/usr/bin/python3
"""The stress suite: hostile and extreme inputs (tests/stress/make_inputs.py), each run through the
real `pbvr` and held to the contract: a correct image (E against `pbvr raycast` within the noise of
the render itself: E(render, raycast) <= 1.25 sigma + 1 with sigma = E(render, render') / sqrt(2),
the second render with another seed, eq. 17 on the 0-255 scale: E over ~2000 pixels varies by a
few per cent, so an unbiased render passes by a wide margin, and a bias above 0.75 sigma fails), or a clear one-line error naming the problem with the
right exit code (2 usage/scene, 3 data, 4 device) on every rank, within a time bound, with no input
changed (SHA-256 of every input before and after). Prints the table (case, class, expected,
observed exit code, E or message, seconds, peak RSS) and writes it to OUT/stress-table.md.

Usage: run_stress.py --pbvr BUILD/pbvr --out DIR [--long] [--jobs N]
--long (or PBVR_STRESS_LONG=1): finer meshes, more passes and randomly cut copies of every input.
--jobs (or PBVR_STRESS_JOBS; default: the cores): cases run at once; the mpirun cases run alone
after them. CI mode writes the images as 8-bit .png and computes E here (numpy, VTK's PNG reader;
checked once against `pbvr compare`; the rounding to 8 bits is within the bound's one level); the
long mode writes float .exr and asks `pbvr compare`.
Exit status: 0 when every case not listed in EXPECTED_TO_FAIL_UNTIL_MERGED keeps its contract."""
import argparse
import concurrent.futures
import contextlib
import hashlib
import json
import math
import os
import random
import re
import shutil
import subprocess
import sys
import tempfile
import threading
import time

HERE = os.path.dirname(os.path.abspath(__file__))

# Cases whose contract needs work on other branches; the integrator removes a name once its
# branch is merged (the suite then holds it to the contract like every other case).
EXPECTED_TO_FAIL_UNTIL_MERGED = {
    # empty: the work budget, near-eye refinement, clipping range, local units and id checks are in
}

# Contract breaks the suite found that no branch has taken on yet: reported as "open", not failing CI.
OPEN_FINDINGS = {
}


def sha(path):
    h = hashlib.sha256()
    with open(path, "rb") as f:
        h.update(f.read())
    return h.hexdigest()


def tree_hashes(d):
    return {n: sha(os.path.join(d, n)) for n in sorted(os.listdir(d)) if os.path.isfile(os.path.join(d, n))}


def scene(mesh, camera=None, tf_range=(0.0, 1.0), passes=16, seed=7, size=48, extra=None):
    s = {"mesh": mesh, "field": "f",
         "image": {"width": size, "height": size, "background": [0.1, 0.2, 0.3]},
         "camera": camera or {"position": [0.4, 0.7, 2.5], "focal_point": [0, 0, 0], "view_up": [0, 1, 0]},
         "transfer_function": {"RGBPoints": [0, 0, 0, 1, 0.5, 1, 1, 1, 1, 1, 0, 0],
                               "Points": [0, 0.2, 0.5, 0, 1, 0.8, 0.5, 0], "unit_distance": 0.5},
         "render": {"passes": passes, "seed": seed}}
    if tf_range is not None:
        s["transfer_function"]["range"] = list(tf_range)
    for k, v in (extra or {}).items():
        s.setdefault(k, {}).update(v) if isinstance(v, dict) else s.__setitem__(k, v)
    return s


def cam_scaled(scale, shift=(0.0, 0.0, 0.0)):
    return {"position": [0.4 * scale + shift[0], 0.7 * scale + shift[1], 2.5 * scale + shift[2]],
            "focal_point": list(shift), "view_up": [0, 1, 0]}


class Runner:
    def __init__(self, pbvr, out, long, jobs):
        self.pbvr, self.out, self.long, self.jobs = os.path.abspath(pbvr), out, long, jobs
        self.inputs = os.path.join(out, "inputs")
        self.rows, self.failures = {}, []
        self.cases = []            # (name, klass, expected, argv, kw) in table order, run by run_all
        self.lock = threading.Lock()
        self.n = 8 if long else 4
        self.passes = 64 if long else 16
        self.ext = ".exr" if long else ".png"  # CI: 8-bit images whose E this script computes
        self.env = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1",
                        OMPI_MCA_mpi_yield_when_idle="1", POCL_MAX_PTHREAD_COUNT=os.environ.get("POCL_MAX_PTHREAD_COUNT", "1"))

    @contextlib.contextmanager
    def session_env(self):
        """self.env with an Open MPI session directory of this call's own, removed after it: concurrent
        singletons sharing /tmp/ompi.HOST.UID race on creating and removing it (orte_init fails)."""
        d = tempfile.mkdtemp(prefix="pbvr-ompi-", dir=os.environ.get("OMPI_MCA_orte_tmpdir_base"))
        try:
            yield dict(self.env, OMPI_MCA_orte_tmpdir_base=d)
        finally:
            shutil.rmtree(d, ignore_errors=True)

    def run(self, name, argv, limit):
        """(exit code, seconds, peak RSS MiB, stderr) of argv under /usr/bin/time, killed at `limit` s."""
        rss_file = os.path.join(self.out, name + ".rss")
        t0 = time.monotonic()
        try:
            with self.session_env() as env:
                p = subprocess.run(["/usr/bin/time", "-f", "%M", "-o", rss_file] + argv, cwd=self.inputs, env=env,
                                   stdout=subprocess.PIPE, stderr=subprocess.PIPE, timeout=limit)
            rc, err = p.returncode, p.stderr.decode(errors="replace")
        except subprocess.TimeoutExpired as e:
            rc, err = "timeout", (e.stderr or b"").decode(errors="replace")
        secs = time.monotonic() - t0
        try:
            rss = int(open(rss_file).read().split()[-1]) / 1024.0
        except (OSError, ValueError, IndexError):
            rss = float("nan")
        err = "\n".join(l for l in err.splitlines() if l.strip() and not l.startswith("Command "))
        return rc, secs, rss, err

    def write_scene(self, name, s):
        path = os.path.join(self.inputs, name + ".json")
        with open(path, "w") as f:
            f.write(s if isinstance(s, str) else json.dumps(s))
        return name + ".json"

    def E_pbvr(self, a, b):
        with self.session_env() as env:
            p = subprocess.run([self.pbvr, "compare", a, b], cwd=self.out, env=env, stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE)
        m = re.search(r"\bE\s*[=:]?\s*([0-9.eE+-]+|nan|inf)", p.stdout.decode() + p.stderr.decode())
        return float(m.group(1)) if m else float("nan")

    def E(self, a, b):
        """Eq. 17 on the 0-255 scale, sqrt(sum over pixels of dR^2 + dG^2 + dB^2 / M), of two images."""
        if self.long:
            return self.E_pbvr(a, b)
        import numpy
        rgb = [self.read_png(p) for p in (a, b)]
        if any(x is None for x in rgb) or rgb[0].shape != rgb[1].shape:
            return float("nan")
        d = 255.0 * (rgb[0][:, :3] - rgb[1][:, :3])
        return math.sqrt(float(numpy.sum(d * d)) / rgb[0].shape[0])

    def read_png(self, path):
        """RGB per pixel in [0, 1] of an 8-bit .png (VTK's PNG reader), or None."""
        if not os.path.exists(path):
            return None
        with self.lock:  # one VTK pipeline at a time
            import vtk
            from vtk.util.numpy_support import vtk_to_numpy
            r = vtk.vtkPNGReader()
            r.SetFileName(path)
            r.Update()
            a = r.GetOutput().GetPointData().GetScalars()
            return None if a is None else vtk_to_numpy(a).astype("float64") / 255.0

    def case(self, name, klass, expected, argv, limit=60.0, words=(), image=None, mpi=0):
        """Queues a case. expected: an exit code, 'image' (exit 0 and E within the render's noise) or 'nonzero'."""
        self.cases.append((name, klass, expected, argv, dict(limit=limit, words=words, image=image, mpi=mpi)))

    def run_case(self, name, klass, expected, argv, limit=60.0, words=(), image=None, mpi=0):
        before = tree_hashes(self.inputs)
        cmd = argv
        if mpi:
            cmd = ["mpirun", "--oversubscribe", "--bind-to", "none", "-np", str(mpi)] + argv
        rc, secs, rss, err = self.run(name, cmd, limit)
        observed, ok = "", True
        lines = [l for l in err.splitlines() if "pbvr" in l or "error" in l.lower()]
        if expected == "image":
            ok = rc == 0
            if ok:
                e_ref, e_noise, problems = self.check_image(image)
                observed = f"E {e_ref:.2f} (noise E {e_noise:.2f})" + "".join("; " + p for p in problems)
                # a volume in view renders with noise: none means an empty (background) image
                ok = math.isfinite(e_ref) and e_noise > 0.5 and e_ref <= 1.25 * e_noise / math.sqrt(2.0) + 1.0
            else:
                observed = (lines[0] if lines else err.splitlines()[-1] if err else "")[:110]
        else:
            msg = lines[0] if lines else (err.splitlines()[0] if err else "")
            observed = msg[:110]
            if expected == "nonzero":
                ok = rc not in (0, "timeout")
            else:
                ok = rc == expected
                # one clear line per rank: no stack trace, the named words present
                ok = ok and bool(msg) and all(w.lower() in err.lower() for w in words) and "terminate called" not in err
        after = tree_hashes(self.inputs)
        changed = [k for k in before if after.get(k) != before[k]]
        if changed:
            ok, observed = False, "INPUT CHANGED: " + ", ".join(changed)
        if rc == "timeout":
            ok = False
        xfail = EXPECTED_TO_FAIL_UNTIL_MERGED.get(name) or OPEN_FINDINGS.get(name)
        verdict = ("pass" if ok else "FAIL") if not xfail else ("XPASS (" + xfail + ")" if ok else "xfail (" + xfail + ")")
        with self.lock:
            if not ok and not xfail:
                self.failures.append(name)
            self.rows[name] = (name, klass, str(expected), str(rc), observed.replace("|", "/"), f"{secs:.1f}",
                               f"{rss:.0f}", verdict)
            print(f"{name:24s} {str(rc):8s} {verdict:22s} {secs:6.1f}s {observed}", flush=True)

    def check_image(self, spec):
        """E of the render against `pbvr raycast` (of the reference scene), and E between the render and
        a render with another seed. The scenes were written when the case was queued."""
        first, other, reference = spec
        stem = os.path.join(self.out, os.path.basename(first)[: -len(self.ext)])
        second, ref = stem + "-seed2" + self.ext, stem + "-ray" + self.ext
        problems = []
        for argv in ([self.pbvr, "render", other, "-o", second], [self.pbvr, "raycast", reference, "-o", ref, "--threads", "1"]):
            with self.session_env() as env:
                p = subprocess.run(argv, cwd=self.inputs, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                                   timeout=300)
            if p.returncode != 0:
                problems.append(f"{argv[1]} {argv[2]}: exit {p.returncode}: " + p.stderr.decode(errors="replace").strip()[:200])
        return self.E(first, ref), self.E(first, second), problems

    def image_case(self, name, klass, mesh, reference=None, **kw):
        """reference: the scene `pbvr raycast` renders for E (default: the case's own scene)."""
        s = scene(mesh, passes=self.passes, **kw)
        sf = self.write_scene(name, s)
        other = dict(s, render=dict(s["render"], seed=s["render"]["seed"] + 1000))
        of = self.write_scene(name + "-seed2", other)
        rf = self.write_scene(name + "-reference", reference) if reference else sf
        img = os.path.join(self.out, name + self.ext)
        self.case(name, klass, "image", [self.pbvr, "render", sf, "-o", img], image=(img, of, rf))

    def error_case(self, name, klass, code, scene_text, words=(), mpi=0, limit=60.0):
        sf = self.write_scene(name, scene_text)
        self.case(name, klass, code, [self.pbvr, "render", sf, "-o", os.path.join(self.out, name + ".png")],
                  words=words, mpi=mpi, limit=limit)

    def run_all(self):
        """The queued cases: those without mpirun `jobs` at a time, then the mpirun ones alone (each
        needs the cores, and the killed rank's timing would stretch under load)."""
        alone = [c for c in self.cases if c[4]["mpi"]]
        pooled = [c for c in self.cases if not c[4]["mpi"]]
        with concurrent.futures.ThreadPoolExecutor(max_workers=self.jobs) as pool:
            for f in [pool.submit(self.run_case, n, k, e, a, **kw) for n, k, e, a, kw in pooled]:
                f.result()
        for n, k, e, a, kw in alone:
            self.run_case(n, k, e, a, **kw)
        if not self.long:
            self.check_e_against_compare()

    def check_e_against_compare(self):
        """This script's E (CI mode) is `pbvr compare`'s: checked on one pair of the run's images."""
        a, b = os.path.join(self.out, "box" + self.ext), os.path.join(self.out, "box-seed2" + self.ext)
        mine, theirs = self.E(a, b), self.E_pbvr(a, b)
        ok = math.isfinite(mine) and abs(mine - theirs) <= 1e-3 * max(1.0, theirs)
        print(f"E of box vs box-seed2: {mine:.6f} here, {theirs:.6f} by pbvr compare", flush=True)
        if not ok:
            self.failures.append("E-check")

    def all(self):
        os.makedirs(self.inputs, exist_ok=True)
        subprocess.run(["/usr/bin/python3", os.path.join(HERE, "make_inputs.py"), self.inputs, str(self.n)], check=True)
        # meshes: a correct image
        for name, mesh in (("box", "box.vtu"), ("degenerate-cells", "degenerate.vtu"), ("inverted-cells", "inverted.vtu"),
                           ("twisted-hexes", "twisted-hex.vtu"), ("legacy-vtk", "box.vtk"),
                           ("pvtu-two-pieces", "two-pieces.pvtu")):
            self.image_case(name, "mesh: " + name.replace("-", " "), mesh)
        # A cell listed twice is a broken mesh (both copies would render): a data error naming both cells.
        self.error_case("duplicate-cells", "mesh: duplicate cells", 3, scene("duplicate.vtu"),
                        words=("duplicate.vtu", "repeats cell", "same points"))
        # Distinct cells that overlap are two media in one place: their extinction adds, so every cube
        # covered twice renders as the box with half the unit distance (docs/stress.md).
        self.image_case("overlapping-cells", "mesh: overlapping distinct cells", "overlapping.vtu",
                        reference=scene("box.vtu", passes=self.passes,
                                        extra={"transfer_function": {"unit_distance": 0.25}}))
        # Work that would run away (about 1e12 candidates and more): refused by the work budget, exit 2,
        # with what to change (docs/scene.md, render.work_budget).
        self.error_case("huge-cell", "mesh: huge cell", 2, scene("huge-cell.vtu", passes=self.passes),
                        words=("work budget", "passes"))
        self.image_case("scale-1e13", "extreme scale", "scale-1e13.vtu", camera=cam_scaled(1e13, (3e13, 0, 0)),
                        extra={"transfer_function": {"unit_distance": 0.5e13}})
        self.image_case("scale-1e-14", "extreme scale", "scale-1e-14.vtu", camera=cam_scaled(1e-14, (1.0, 0, 0)),
                        extra={"transfer_function": {"unit_distance": 0.5e-14}})
        self.image_case("field-1e-38", "extreme field", "field-1e-38.vtu", tf_range=(0.0, 1e-38))
        self.image_case("field-1e30", "extreme field", "field-1e30.vtu", tf_range=(0.0, 1e30))
        self.image_case("constant-no-range", "extreme field", "field-constant.vtu", tf_range=None)
        self.image_case("camera-inside", "extreme camera", "box.vtu",
                        camera={"position": [0.05, 0.02, 0.1], "focal_point": [0, 0, -1], "view_up": [0, 1, 0]})
        self.error_case("tiny-view-angle", "extreme camera", 2,
                        scene("box.vtu", passes=self.passes,
                              camera={"position": [0.4, 0.7, 2.5], "focal_point": [0, 0, 0], "view_up": [0, 1, 0],
                                      "view_angle": 1e-4}),
                        words=("work budget", "passes"))
        self.image_case("far-focal-point", "extreme camera", "box.vtu",
                        camera={"position": [0.0, 0.0, 2.0], "focal_point": [0, 0, -500], "view_up": [0, 1, 0]})
        # data errors (3), scene errors (2)
        self.error_case("field-nan", "extreme field", 3, scene("field-nan.vtu"), words=("nan",))
        self.error_case("duplicate-ids", "mesh: duplicate ids", 3, scene("duplicate-ids.vtu"), words=("GlobalCellIds",))
        self.error_case("missing-mesh", "missing file", 3, scene("nowhere.vtu"), words=("nowhere.vtu",))
        self.error_case("pvtu-missing-piece", "malformed .pvtu", 3, scene("missing-piece.pvtu"), words=("missing-piece_9",))
        self.error_case("pvtu-piece-twice", "malformed .pvtu", 3, scene("piece-twice.pvtu"), words=("piece-twice_0",))
        self.error_case("pvtu-components", "malformed .pvtu", 3, scene("components.pvtu"), words=("component",))
        self.error_case("pvtu-truncated", "malformed .pvtu", 3, scene("truncated.pvtu"))
        self.error_case("vtk-truncated", "malformed legacy .vtk", 3, scene("truncated.vtk"))
        self.error_case("vtk-garbage", "malformed legacy .vtk", 3, scene("garbage.vtk"))
        self.error_case("vtk-wrong-count", "malformed legacy .vtk", 3, scene("wrong-count.vtk"))
        self.error_case("exodus-garbage", "malformed Exodus", 3, scene("garbage.exo"))
        self.error_case("exodus-empty", "malformed Exodus", 3, scene("empty.exo"))
        self.error_case("exodus-magic-only", "malformed Exodus", 3, scene("magic-only.exo"))
        good = json.dumps(scene("box.vtu"))
        self.error_case("json-truncated", "malformed JSON", 2, good[: len(good) // 2], words=("json",))
        self.error_case("json-not-object", "malformed JSON", 2, "[1, 2, 3]")
        self.error_case("json-wrong-type", "malformed JSON", 2, scene("box.vtu", extra={"render": {"passes": "many"}}),
                        words=("render.passes",))
        self.error_case("json-unknown-key", "malformed JSON", 2, scene("box.vtu", extra={"render": {"pases": 4}}),
                        words=("pases",))
        self.error_case("json-huge-number", "malformed JSON", 2, good.replace('"passes": %d' % 16, '"passes": 1e400'))
        self.error_case("json-binary", "malformed JSON", 2, "\x00\xff\xfe{" * 50)
        # ranks: a piece only rank 1 reads is corrupt; a rank killed mid-frame
        self.error_case("failing-rank", "failing rank (mpirun -np 2)", 3, scene("corrupt-piece.pvtu"), mpi=2)
        sf = self.write_scene("killed-rank", scene("box.vtu", passes=4096, size=256))
        kill = ('if [ "$OMPI_COMM_WORLD_RANK" = 1 ]; then (sleep 1; kill -9 $$) & fi; exec "$0" "$@"')
        self.case("killed-rank", "killed rank (mpirun -np 2)", "nonzero",
                  ["sh", "-c", kill, self.pbvr, "render", sf, "-o", os.path.join(self.out, "killed.png")], mpi=2)
        if self.long:
            self.cut_copies()
        self.run_all()

    def cut_copies(self):
        """Long mode: every input cut at random lengths: a data or scene error, never a crash or hang."""
        rnd = random.Random(20)
        for src in ("box.vtu", "box.vtk", "two-pieces_0.vtu", "hex.vtu"):
            data = open(os.path.join(self.inputs, src), "rb").read()
            for k in range(10):
                cut = rnd.randrange(1, len(data))
                name = f"cut-{k}-{src}"
                open(os.path.join(self.inputs, name), "wb").write(data[:cut])
                self.error_case(f"cut-{k}-{src.replace('.', '-')}", "cut " + src, 3, scene(name))

    def table(self):
        head = ["case", "input class", "expected", "exit", "E or message", "s", "peak RSS MiB", "verdict"]
        lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        lines += ["| " + " | ".join(self.rows[c[0]]) + " |" for c in self.cases if c[0] in self.rows]
        return "\n".join(lines) + "\n"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--pbvr", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--long", action="store_true", default=os.environ.get("PBVR_STRESS_LONG") == "1")
    ap.add_argument("--jobs", type=int, default=int(os.environ.get("PBVR_STRESS_JOBS", "0")) or os.cpu_count() or 2)
    a = ap.parse_args()
    a.out = os.path.abspath(a.out)
    if os.path.exists(a.out):
        shutil.rmtree(a.out)
    os.makedirs(a.out)
    r = Runner(a.pbvr, a.out, a.long, max(1, a.jobs))
    t0 = time.monotonic()
    r.all()
    table = r.table()
    with open(os.path.join(a.out, "stress-table.md"), "w") as f:
        f.write(f"Stress suite ({'long' if a.long else 'CI'} mode, {r.jobs} at a time), {time.monotonic() - t0:.0f} s\n\n"
                + table)
    print(table)
    if r.failures:
        print("stress: contract broken by: " + ", ".join(r.failures), file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
