#!/usr/bin/env python3
"""Writes docs/performance.md and docs/images/perf-*.png from the JSON files that
scripts/bench-report.sh leaves in <build>/bench-results. Standard library only; plots by gnuplot."""
import argparse
import datetime
import glob
import json
import math
import os
import random
import re
import shutil
import statistics
import subprocess
import sys
import tempfile

MODES = ["dvr", "mimp-cylindrical", "mimp-conical", "aimc-image", "aimc-object", "vpimc"]
SCENE_MODE = {"engine": "aimc-image", "ct-head": "vpimc"}
REAL = ["engine", "ct-head"]
FAST = ["fast", "fast-core", "fast-dense", "fast-views", "fast-sizes", "fast-schemes", "fast-phantoms"]
MIB = 1024.0 * 1024.0


def parse_name(run_name):
    parts = run_name.split("/")
    keys = {"family": parts[0]}
    for part in parts[1:]:
        if ":" in part:
            k, v = part.split(":", 1)
            if k in ("iterations", "repeats", "min_time"):
                continue
            keys[k] = v
    return keys


def load_runs(results):
    """{run_name: {"time_ms": median, "counters": {...}, "reps": n, "error": str|None}}, and
    where the file holds each repetition: "frames" (real ms), "cpu_frames" and "entries"."""
    runs = {}
    iterations = {}
    spreads = {}  # key -> (stddev ms, repetitions) of an aggregated run
    for path in sorted(glob.glob(os.path.join(results, "*.json"))):
        try:
            doc = json.load(open(path))
        except (json.JSONDecodeError, OSError):
            continue
        if "benchmarks" not in doc:
            continue
        for b in doc["benchmarks"]:
            name = b.get("run_name", b["name"])
            name = re.sub(r"/(iterations:\d+|real_time|manual_time|process_time)", "", name)
            file_key = os.path.basename(path)[:-5]
            key = (file_key, name)
            if b.get("error_occurred"):
                runs[key] = {"error": b.get("error_message", "error")}
                continue
            unit = {"ns": 1e-6, "us": 1e-3, "ms": 1.0, "s": 1e3}[b.get("time_unit", "ns")]
            if b.get("run_type") == "aggregate":
                if b.get("aggregate_name") == "stddev":
                    spreads[key] = (b["real_time"] * unit, b.get("repetitions"))
                if b.get("aggregate_name") == "median":
                    runs[key] = {"time_ms": b["real_time"] * unit,
                                 "cpu_ms": b["cpu_time"] * unit, "counters": b, "reps": None,
                                 "error": None}
            else:
                iterations.setdefault(key, []).append((b["real_time"] * unit, b, unit))
    for key, items in iterations.items():
        if key in runs and runs[key].get("error"):
            continue
        if key in runs:  # an aggregated run that kept its repetitions in the file as well
            runs[key]["frames"] = [t for t, _, _ in items]
            runs[key]["cpu_frames"] = [b["cpu_time"] * u for _, b, u in items]
            runs[key]["entries"] = [b for _, b, _ in items]
            continue
        median = statistics.median(t for t, _, _ in items)
        cpu = statistics.median(b["cpu_time"] * u for _, b, u in items)
        closest = min(items, key=lambda item: abs(item[0] - median))[1]
        runs[key] = {"time_ms": median, "cpu_ms": cpu, "counters": closest, "reps": len(items),
                     "error": None, "frames": [t for t, _, _ in items],
                     "cpu_frames": [b["cpu_time"] * u for _, b, u in items],
                     "entries": [b for _, b, _ in items]}
        if len(items) > 1:
            spreads[key] = (statistics.stdev(t for t, _, _ in items), len(items))
    for key, (sd, reps) in spreads.items():
        if key in runs and not runs[key].get("error") and reps:
            runs[key]["stddev_ms"], runs[key]["reps"] = sd, reps
    return runs


def frames_of(path):
    """Each repetition of a Google Benchmark JSON file (no aggregates, no errors): (entry, real
    ms, CPU ms); nothing when the file is missing or unreadable."""
    try:
        doc = json.load(open(path))
    except (json.JSONDecodeError, OSError):
        return []
    out = []
    for b in doc.get("benchmarks", []):
        if b.get("run_type") == "aggregate" or b.get("error_occurred"):
            continue
        unit = {"ns": 1e-6, "us": 1e-3, "ms": 1.0, "s": 1e3}[b.get("time_unit", "ns")]
        out.append((b, b["real_time"] * unit, b["cpu_time"] * unit))
    return out


class Results:
    def __init__(self, results):
        self.dir = results
        self.runs = load_runs(results)

    def find(self, files=None, **want):
        want = {k: str(v) for k, v in want.items()}
        for (file_key, name), run in self.runs.items():
            if files and file_key not in files:
                continue
            keys = parse_name(name)
            if all(keys.get(k) == v for k, v in want.items()):
                return run
        return None

    def ms(self, files=None, cpu=False, **want):
        run = self.find(files, **want)
        if not run or run.get("error"):
            return None
        return run["cpu_ms" if cpu else "time_ms"]


def median_error(run):
    """The standard error of a run's median time (1.2533 sd / sqrt(n), as for a normal sample),
    or None without a spread."""
    if not run or run.get("error") or not run.get("stddev_ms") or not run.get("reps"):
        return None
    return 1.2533 * run["stddev_ms"] / math.sqrt(run["reps"])


BOOTSTRAP_ROUNDS = 2000


def spread(run, cpu=False):
    """What a run says about its median's uncertainty: its repetitions' times where the file
    holds them, else (median, standard error of the median), else None."""
    if not run or run.get("error"):
        return None
    frames = run.get("cpu_frames" if cpu else "frames")
    if frames and len(frames) > 1:
        return list(frames)
    se = None if cpu else median_error(run)
    return (run["time_ms"], se) if se else None


def ratio_interval(num, den, key):
    """The 95% interval of median(num) / median(den), each side a spread(): a percentile
    bootstrap of the two sides' repetitions, resampled independently (the runs interleave their
    repetitions at random, so neither side's repetition i belongs with the other's), or, where a
    side has only its median and standard error, a normal interval of the ratio's logarithm.
    Seeded by `key`, so the same results give the same page. None without a spread."""
    if num is None or den is None:
        return None
    if isinstance(num, list) and isinstance(den, list):
        rng = random.Random(key)
        ratios = sorted(
            statistics.median(rng.choices(num, k=len(num))) /
            statistics.median(rng.choices(den, k=len(den))) for _ in range(BOOTSTRAP_ROUNDS))
        return ratios[int(0.025 * BOOTSTRAP_ROUNDS)], ratios[int(0.975 * BOOTSTRAP_ROUNDS) - 1]

    def log_moments(side):
        if isinstance(side, list):
            m = statistics.median(side)
            return m, 1.2533 * statistics.stdev(side) / math.sqrt(len(side)) / m
        return side[0], side[1] / side[0]
    (a, ra), (b, rb) = log_moments(num), log_moments(den)
    half = 1.96 * math.hypot(ra, rb)
    return a / b * math.exp(-half), a / b * math.exp(half)


def median_interval(values, key):
    """The 95% interval of median(values): a percentile bootstrap (BOOTSTRAP_ROUNDS resamples,
    seeded by `key`). None with fewer than two values."""
    if not values or len(values) < 2:
        return None
    rng = random.Random(key)
    medians = sorted(statistics.median(rng.choices(values, k=len(values)))
                     for _ in range(BOOTSTRAP_ROUNDS))
    return medians[int(0.025 * BOOTSTRAP_ROUNDS)], medians[int(0.975 * BOOTSTRAP_ROUNDS) - 1]


def thread_rounds_of(r):
    """The 1 → 2 thread runs measured at one moment (the bench's threads/ family, file
    thread-rounds): per (scene, mode), each repetition's speed-up (the faster CPU's pinned
    1-thread time over the 2-thread time, a median over its rounds), and the medians over the
    repetitions of the speed-up, of what the two CPUs allowed, of the share of their capacity,
    and of the times."""
    out = {}
    for (file_key, name), run in r.runs.items():
        keys = parse_name(name)
        if file_key != "thread-rounds" or keys.get("family") != "threads" or run.get("error"):
            continue
        entries = [e for e in (run.get("entries") or [run["counters"]]) if e.get("speed_up")]
        if not entries:
            continue
        med = lambda f: statistics.median(f(e) for e in entries)  # noqa: E731
        out[(keys.get("scene"), keys.get("mode"))] = {
            "speed_ups": [e["speed_up"] for e in entries], "speed_up": med(lambda e: e["speed_up"]),
            "allowed": med(lambda e: e["allowed"]), "capacity": med(lambda e: e["capacity"]),
            "cpu0": med(lambda e: e["ms_1_thread_cpu0"]), "cpu1": med(lambda e: e["ms_1_thread_cpu1"]),
            "t1": med(lambda e: min(e["ms_1_thread_cpu0"], e["ms_1_thread_cpu1"])),
            "t2": med(lambda e: e["ms_2_threads"]),
            "rounds": sum(int(e.get("rounds", 0)) for e in entries)}
    return out


def judge(value, interval, ok):
    """"met", "missed" or "undecided": met when the whole 95% interval meets the target, missed
    when none of it does, undecided when it straddles the threshold (the run's own noise could
    give either verdict). Without an interval the median decides. None without a value."""
    if value is None:
        return None
    if interval is None:
        return "met" if ok(value) else "missed"
    lo, hi = (ok(x) for x in interval)
    return "met" if lo and hi else ("missed" if not lo and not hi else "undecided")


def case_verdict(state):
    return {None: "n/a", "met": "met", "missed": "**missed**",
            "undecided": "undecided"}[state]


def target_state(states):
    """A target over its cases: met when every case is met, missed when any case is, else
    undecided; None without cases."""
    states = [s for s in states if s]
    if not states:
        return None
    if all(s == "met" for s in states):
        return "met"
    return "missed" if "missed" in states else "undecided"


def target_counts(states):
    """"12 cases: 2 met, 3 undecided, 7 missed" (the states that occur)."""
    states = [s for s in states if s]
    if not states:
        return ""
    parts = [f"{states.count(s)} {s}" for s in ("met", "undecided", "missed") if states.count(s)]
    return f"{len(states)} case{'s' if len(states) > 1 else ''}: " + ", ".join(parts)


def fmt_interval(interval, digits=1, suffix="×"):
    if interval is None:
        return "n/a"
    return f"{fmt(interval[0], digits)}–{fmt(interval[1], digits)}{suffix}"


def fast(r, scene, mode, size=512, threads=2, view="scene", scheme="scene", opt="default",
         cpu=False):
    return r.ms(FAST, cpu, scene=scene, backend="fast", mode=mode, scheme=scheme, size=size,
                view=view, threads=threads, opt=opt)


def fmt(x, digits=1):
    if x is None:
        return "n/a"
    if abs(x) >= 100:
        return f"{x:.0f}"
    return f"{x:.{digits}f}"


def verdict(ok):
    return "n/a" if ok is None else ("met" if ok else "**missed**")


def gnuplot(script, data_files, out_png):
    if not shutil.which("gnuplot"):
        return False
    with tempfile.TemporaryDirectory() as tmp:
        for name, text in data_files.items():
            open(os.path.join(tmp, name), "w").write(text)
        tmp_png = os.path.abspath(out_png) + ".part"
        full = (f"set terminal pngcairo size 800,500 noenhanced\nset output '{tmp_png}'\n"
                "set grid\nset key top left\n" + script)
        proc = subprocess.run(["gnuplot"], input=full.encode(), cwd=tmp, capture_output=True)
        if proc.returncode != 0 or not os.path.exists(tmp_png):
            print(proc.stderr.decode(errors="replace"))
            return False
        os.replace(tmp_png, os.path.abspath(out_png))
    return True


def bash_times_children(text):
    """CPU seconds (user + system) of the finished children in the output of bash's `times`
    (its second line, e.g. "1m2.500s 0m0.250s"), or None."""
    lines = text.split("\n")
    if len(lines) < 2:
        return None
    seconds = 0.0
    fields = lines[1].split()
    if len(fields) != 2:
        return None
    for field in fields:
        m = re.fullmatch(r"(\d+)m([\d.]+)s", field)
        if not m:
            return None
        seconds += 60 * int(m.group(1)) + float(m.group(2))
    return seconds


def other_processes(cpustat_start, cpustat_end, children_start, children_end, clk_tck, cpus):
    """What the machine did besides the run, from /proc/stat's cpu line at its start and end
    and the CPU time of the script's children (bash's `times`) at both: {"wall_s", "busy_s",
    "ours_s", "others_s", "others_cpus" (others_s / wall_s: CPUs kept busy by other jobs on
    average), "steal_s"}, or None where a file is missing or malformed."""
    try:
        a = [int(x) for x in cpustat_start.split()[1:9]]
        b = [int(x) for x in cpustat_end.split()[1:9]]
        tick = float(clk_tck)
    except (ValueError, IndexError):
        return None
    ours_start, ours_end = bash_times_children(children_start), bash_times_children(children_end)
    if len(a) < 8 or len(b) < 8 or ours_start is None or ours_end is None or not cpus:
        return None
    d = [y - x for x, y in zip(a, b)]  # user nice system idle iowait irq softirq steal
    wall = sum(d) / tick / cpus
    if wall <= 0:
        return None
    busy = (d[0] + d[1] + d[2] + d[5] + d[6]) / tick
    ours = ours_end - ours_start
    others = max(0.0, busy - ours)
    return {"wall_s": wall, "busy_s": busy, "ours_s": ours, "others_s": others,
            "others_cpus": others / wall, "steal_s": d[7] / tick}


# A run counts as loaded when other jobs kept this much of a CPU busy on average. The kernel's
# own threads and the tick accounting's rounding stay well under it on an idle machine.
LOADED_OTHER_CPUS = 0.1


def images_alike(like):
    """The peer's likeness figures (vtk_peer.py --like): True when the two images look alike
    (coverage overlap >= 0.95, luminance correlation >= 0.85 and at least 0.3 above the
    mirrored image's, mean absolute linear-luminance difference <= 0.1), False when not, None
    when not checked."""
    if not like:
        return None
    iou, corr = like.get("coverage_iou"), like.get("luminance_correlation")
    mcorr = like.get("mirrored_luminance_correlation")
    diff = like.get("mean_abs_luminance_difference")
    return (iou is not None and corr is not None and diff is not None and iou >= 0.95 and
            corr >= 0.85 and (mcorr is None or corr - mcorr >= 0.3) and diff <= 0.1)


# Every symbol of each profile (profile-*.all), summed by the part of the renderer it
# belongs to: first matching pattern wins.
PROFILE_GROUPS = [
    ("SIMD kernel (phase B)", r"ClassifyBatchImpl|classifyBatch"),
    ("lattice walk", r"LatticeWalker::|[Nn]earestVoxelsInCell|buildCellPyramid"),
    ("phases A and C (events, lanes, compositing)",
     r"render tile body|renderPixel|::over\b|sampleRule|emitEvents|Compositor|runKernels|"
     r"nextChunk|__ieee754_log|setRayLights|PixelRays|drawn|ruleThreshold|needsOf|Event|"
     r"TBB body of FastRenderer::render|LiveSamples|liveSamples|latticeRangeInBox|"
     r"SamplePositions|samplePositions"),
    ("footprint pass and 2D maps",
     r"traceFootprints|FootprintTracer|GreatestLastDepthSearch|TileHulls|footprintMasks|RegionHulls|rtc|embree|Importance|dilate|"
     r"boxAverage|chamfer|TileCrossings|ProxyTracer|closestHits"),
    ("set-up and loading (first frame, volume)",
     r"makeFieldData|cellRanges|valueRange|StepCache|regionVoxels|regionBoundaryMesh|"
     r"markAllLive|inflate|do_lookup|"
     r"_dl_|png|itk|"
     r"Nifti|nifti|gz|z_|adler|crc"),
    ("memory (memset, memcpy, allocation)", r"memset|memcpy|memmove|malloc|free|operator new|"
     r"_int_|page_fault|clear_page"),
    # What is left of TBB once the inlined loop bodies are named by their functions
    # (scripts/bench-report.sh): its scheduler, and bodies whose names perf did not demangle.
    ("TBB scheduling", r"tbb::|TBB body"),
    ("kernel and hypervisor", r"\[k\]"),
]


def profile_part(symbol):
    """The part of the renderer a profile's symbol belongs to (PROFILE_GROUPS), or "other"."""
    return next((g for g, pattern in PROFILE_GROUPS if re.search(pattern, symbol)), "other")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--results", required=True)
    ap.add_argument("--docs", required=True)
    ap.add_argument("--readme", help="a README whose performance summary block to rewrite")
    args = ap.parse_args()
    r = Results(args.results)
    images = os.path.join(args.docs, "images")
    os.makedirs(images, exist_ok=True)

    def read(name, default=""):
        p = os.path.join(args.results, name)
        return open(p).read() if os.path.exists(p) else default

    lscpu = read("lscpu.txt")
    model = re.search(r"Model name:\s*(.+)", lscpu)
    cpus = re.search(r"^CPU\(s\):\s*(\d+)", lscpu, re.M)
    flags = re.search(r"Flags:\s*(.+)", lscpu)
    simd = [f for f in ("sse4_2", "avx2", "avx512f", "fma") if flags and f in flags.group(1).split()]
    load_start = read("loadavg-start").split()
    load_end = read("loadavg-end").split()
    others = other_processes(read("cpustat-start"), read("cpustat-end"),
                             read("children-cpu-start"), read("children-cpu-end"),
                             read("clk-tck").strip(), int(cpus.group(1)) if cpus else 0)
    quiet_wait = read("quiet-wait").split()
    loaded = os.environ.get("BENCH_LOADED")
    if loaded is None:
        if others:
            loaded = "1" if others["others_cpus"] > LOADED_OTHER_CPUS else "0"
        else:  # runs before December 16 kept only the load average (taken after the build)
            loaded = "1" if load_start and float(load_start[0]) > 1.5 else "0"
    stamp = datetime.datetime.fromtimestamp(
        os.path.getmtime(os.path.join(args.results, "lscpu.txt")), datetime.timezone.utc)

    # The peer's frames of every round (vtk-<scene>-<round>.json; older runs: one vtk-<scene>.json)
    # and the fast DVR frames rendered between its rounds (peer-fast-<scene>-<round>.json).
    vtk, peer_fast = {}, {}
    for scene in REAL:
        frames, cpu_frames, last = [], [], None
        for path in sorted(glob.glob(os.path.join(args.results, f"vtk-{scene}-*.json"))) or \
                [os.path.join(args.results, f"vtk-{scene}.json")]:
            text = open(path).read().strip() if os.path.exists(path) else ""
            if not text:
                continue
            try:
                doc = json.loads(text.splitlines()[-1])
            except json.JSONDecodeError:
                continue
            last = doc
            frames += doc.get("frames", [])
            cpu_frames += doc.get("cpu_frames", [])
        if last:
            vtk[scene] = dict(last)
            if frames:
                vtk[scene]["median_ms"] = statistics.median(frames)
                vtk[scene]["frame_count"] = len(frames)
                vtk[scene]["frames"] = frames
            if cpu_frames:
                vtk[scene]["median_cpu_ms"] = statistics.median(cpu_frames)
        real_ms, cpu_ms = [], []
        for path in sorted(glob.glob(os.path.join(args.results, f"peer-fast-{scene}-*.json"))):
            for _, real, cpu in frames_of(path):
                real_ms.append(real)
                cpu_ms.append(cpu)
        if real_ms:
            peer_fast[scene] = (statistics.median(real_ms), statistics.median(cpu_ms), len(real_ms),
                                real_ms)

    # ---- figures ------------------------------------------------------------------------
    ref_ratio, ref_cpu, mode_cpu, vtk_cpu = {}, {}, {}, {}
    for scene in REAL:
        for mode in MODES:
            ref = r.ms(["reference"], scene=scene, backend="reference", mode=mode, size=512,
                       view="scene", threads=2)
            # The fast frames of the same interleaved run, where it has them (older runs: the
            # core runs').
            same_run = dict(scene=scene, backend="fast", mode=mode, scheme="scene", size=512,
                            view="scene", threads=2, opt="default")
            f = r.ms(["reference"], **same_run) or fast(r, scene, mode)
            ref_ratio[(scene, mode)] = (ref, f, ref / f if ref and f else None)
            ref_c = r.ms(["reference"], True, scene=scene, backend="reference", mode=mode,
                         size=512, view="scene", threads=2)
            f_c = r.ms(["reference"], True, **same_run) or fast(r, scene, mode, cpu=True)
            ref_cpu[(scene, mode)] = ref_c / f_c if ref_c and f_c else None
    mode_ratio = {}
    for scene in REAL + ["spheres-256"]:
        dvr = fast(r, scene, "dvr")
        for mode in MODES:
            f = fast(r, scene, mode)
            mode_ratio[(scene, mode)] = (f, f / dvr if f and dvr else None)
            f_c, dvr_c = fast(r, scene, mode, cpu=True), fast(r, scene, "dvr", cpu=True)
            mode_cpu[(scene, mode)] = f_c / dvr_c if f_c and dvr_c else None
    view_ratio = {}
    for scene in REAL:
        for mode in MODES:
            per_view = [fast(r, scene, mode, view=az) for az in (0, 72, 144, 216, 288)]
            per_dvr = [fast(r, scene, "dvr", view=az) for az in (0, 72, 144, 216, 288)]
            ratios = [a / b for a, b in zip(per_view, per_dvr) if a and b]
            view_ratio[(scene, mode)] = (per_view, max(ratios) if ratios else None)
    thread_ratio = {}
    for scene in REAL:
        for mode in MODES:
            t1, t2 = fast(r, scene, mode, threads=1), fast(r, scene, mode, threads=2)
            thread_ratio[(scene, mode)] = (t1, t2, t1 / t2 if t1 and t2 else None)
    # Where the run has them, the pinned rounds decide (thread_rounds_of): the core runs' 1- and
    # 2-thread frames of a case lie minutes apart, across changes of the vCPUs' speed.
    thread_rounds = thread_rounds_of(r)
    thread_core = dict(thread_ratio)
    for key, p in thread_rounds.items():
        if key in thread_ratio:
            thread_ratio[key] = (p["t1"], p["t2"], p["speed_up"])
    vtk_ratio = {}
    for scene in REAL:
        # The fast frames between the peer's rounds where the run has them, else the core runs'.
        f = peer_fast[scene][0] if scene in peer_fast else fast(r, scene, "dvr")
        v = vtk.get(scene, {}).get("median_ms")
        vtk_ratio[scene] = (v, f, v / f if v and f else None)
        v_c = vtk.get(scene, {}).get("median_cpu_ms")
        f_c = peer_fast[scene][1] if scene in peer_fast else fast(r, scene, "dvr", cpu=True)
        vtk_cpu[scene] = (v_c, f_c, v_c / f_c if v_c and f_c else None)

    # 95% intervals of the target ratios, from the spread of each side's repetitions in the run
    # the ratio comes from (ratio_interval).
    def fast_run(scene, mode, threads=2, files=None):
        want = dict(scene=scene, backend="fast", mode=mode, scheme="scene", size=512,
                    view="scene", threads=threads, opt="default")
        return r.find(files or FAST, **want)

    ref_interval, mode_interval, thread_interval, vtk_interval = {}, {}, {}, {}
    for scene in REAL:
        for mode in MODES:
            ref_run = r.find(["reference"], scene=scene, backend="reference", mode=mode,
                             size=512, view="scene", threads=2)
            same = fast_run(scene, mode, files=["reference"])
            f_run = same if same and not same.get("error") else fast_run(scene, mode)
            ref_interval[(scene, mode)] = ratio_interval(spread(ref_run), spread(f_run),
                                                         f"reference/{scene}/{mode}")
            if (scene, mode) in thread_rounds:
                thread_interval[(scene, mode)] = median_interval(
                    thread_rounds[(scene, mode)]["speed_ups"], f"threads/{scene}/{mode}")
            else:
                thread_interval[(scene, mode)] = ratio_interval(
                    spread(fast_run(scene, mode, threads=1)), spread(fast_run(scene, mode)),
                    f"threads/{scene}/{mode}")
    for scene in REAL + ["spheres-256"]:
        for mode in MODES:
            if mode != "dvr":
                mode_interval[(scene, mode)] = ratio_interval(
                    spread(fast_run(scene, mode)), spread(fast_run(scene, "dvr")),
                    f"mode/{scene}/{mode}")
    for scene in REAL:
        if vtk.get(scene, {}).get("frames") and peer_fast.get(scene):
            vtk_interval[scene] = ratio_interval(vtk[scene]["frames"], peer_fast[scene][3],
                                                 f"vtk/{scene}")

    # The pinned 1-thread DVR frames (scripts/bench-report.sh, "cpu pair"): per scene, every
    # frame's ms alone on CPU 0, alone on CPU 1, and on each CPU while the other ran too.
    pinned = {}
    for path in sorted(glob.glob(os.path.join(args.results, "cpu-*.json"))):
        m = re.match(r"cpu-(alone|both)([01])-\d+\.json$", os.path.basename(path))
        if not m:
            continue
        for b, real, _ in frames_of(path):
            scene = parse_name(b.get("run_name", b["name"])).get("scene")
            pinned.setdefault(scene, {}).setdefault((m.group(1), int(m.group(2))), []).append(real)
    # Two independent processes share nothing, so their combined rate (1/t_both0 + 1/t_both1)
    # over one CPU's rate alone is the most any threading of this work can gain here. The two
    # CPUs need not be equally fast, and the 1-thread frame runs on either: against the faster
    # CPU alone this is the ceiling, against the slower an upper end.
    cpu_ceiling = {}
    for scene in REAL:
        p = pinned.get(scene, {})
        alone = [p.get(("alone", c), []) for c in (0, 1)]
        both = [p.get(("both", c), []) for c in (0, 1)]
        if not all(alone) or not all(both):
            continue
        t_alone = [statistics.median(v) for v in alone]
        t_both = [statistics.median(v) for v in both]
        rate = 1.0 / t_both[0] + 1.0 / t_both[1]
        cpu_ceiling[scene] = {"alone": t_alone, "both": t_both,
                              "ceiling": rate * min(t_alone), "upper": rate * max(t_alone)}

    roof = {}
    for side in (64, 256):
        run = r.find(["roofline"], family="roofline", volume=side)
        if run and not run.get("error"):
            roof[side] = (run["counters"].get("samples_per_s"), run["counters"].get("label", ""))
    roof_best = max((v[0] for v in roof.values() if v[0]), default=None)
    # The 64³ roofline run again, its repetitions interleaved at random with the dense frames'
    # (the fast-dense run): the dense fraction compares the two at one phase of the machine,
    # whose speed moves the roofline alone by a third between runs of the same code.
    roof_dense, roof_dense_beside = roof_best, False
    run = r.find(["fast-dense"], family="roofline", volume=64)
    if run and not run.get("error") and run["counters"].get("samples_per_s"):
        roof_dense, roof_dense_beside = run["counters"]["samples_per_s"], True
    gather_ns = {}  # element bits -> ns per gather instruction (one thread, L1-resident table)
    for bits in (32, 64):
        run = r.find(["roofline"], family="gather", bits=bits)
        if run and not run.get("error") and run["counters"].get("ns_per_gather"):
            gather_ns[bits] = (run["counters"]["ns_per_gather"] * 1e9,  # stored in seconds
                               run["counters"].get("lanes"))
    dense, dense_interval = {}, {}
    for scene in REAL:
        run = r.find(FAST, scene=scene, backend="fast", mode="dvr", scheme="scene", size=512,
                     view="scene", threads=1, opt="dense")
        if run and not run.get("error"):
            c = run["counters"]
            # Per CPU second, as the roofline's rate (Google Benchmark's kIsRate divides by CPU
            # time): on a loaded machine wall time would count waiting for a core.
            cpu_s = run["cpu_ms"] / 1000.0
            rate = c.get("samples", 0.0) / cpu_s if cpu_s > 0 else None
            dense[scene] = (rate, c.get("samples"), run["time_ms"])
            # Its interval against the interleaved roofline's repetitions (both per CPU second).
            roof_run = r.find(["fast-dense"], family="roofline", volume=64)
            roof_reps = [b.get("samples_per_s") for b in (roof_run or {}).get("entries", [])]
            dense_reps = [c.get("samples", 0.0) / (t / 1000.0)
                          for t in run.get("cpu_frames", []) if t > 0]
            if roof_dense_beside and len(dense_reps) > 1 and len(roof_reps) > 1 and \
                    all(roof_reps):
                dense_interval[scene] = ratio_interval(dense_reps, roof_reps, f"dense/{scene}")
    memory = {}
    memory_by_mode = {}  # scene -> mode -> the process's high-water mark after that mode's run
    for scene in ["engine", "ct-head", "spheres-256"]:
        peak, raw, base = None, None, None
        for (file_key, name), run in r.runs.items():
            if file_key == f"memory-{scene}" and not run.get("error"):
                c = run["counters"]
                peak = max(peak or 0.0, c.get("peak_rss_MiB", 0.0))
                raw = c.get("raw_volume_MiB")
                base = c.get("baseline_rss_MiB", base)
                m = re.search(r"/mode:([^/]+)/", name)
                if m:
                    memory_by_mode.setdefault(scene, {})[m.group(1)] = c.get("peak_rss_MiB")
        if peak is not None:
            memory[scene] = (peak, raw, 1.5 * raw + 64.0, base)

    # ---- time against samples taken: least-squares lines through series of frames ------------
    def series_points(runs):
        pts = []
        for label, run in runs:
            if run and not run.get("error") and run["counters"].get("samples"):
                pts.append((label, run["counters"]["samples"], run["time_ms"]))
        return pts

    def fit(pts):
        """ms = a + b * samples by least squares; (a, b per M samples, R^2), or None."""
        if len(pts) < 3:
            return None
        xs = [p[1] / 1e6 for p in pts]
        ys = [p[2] for p in pts]
        mx, my = statistics.fmean(xs), statistics.fmean(ys)
        sxx = sum((x - mx) ** 2 for x in xs)
        if sxx <= 0:
            return None
        b = sum((x - mx) * (y - my) for x, y in zip(xs, ys)) / sxx
        a = my - b * mx
        ss_tot = sum((y - my) ** 2 for y in ys)
        ss_res = sum((y - (a + b * x)) ** 2 for x, y in zip(xs, ys))
        return a, b, (1.0 - ss_res / ss_tot) if ss_tot > 0 else 1.0

    linear_series = []
    phantom_sides = (64, 128, 256, 512)
    for opt, title in (("dense", "spheres phantom, dense DVR (no skipping or early termination), "
                                 "volume 64³ to 512³, 512²"),):
        pts = series_points(
            (f"{n}³", r.find(FAST, scene=f"spheres-{n}", backend="fast", mode="dvr",
                             scheme="scene", size=512, view="scene", threads=2, opt=opt))
            for n in phantom_sides)
        linear_series.append((title, pts, fit(pts)))
    for scene in REAL:
        for mode in ("dvr", SCENE_MODE[scene]):
            pts = series_points(
                (f"{size}²", r.find(FAST, scene=scene, backend="fast", mode=mode, scheme="scene",
                                    size=size, view="scene", threads=2, opt="default"))
                for size in (256, 512, 1024))
            linear_series.append((f"{scene} {mode}, image 256² to 1024²", pts, fit(pts)))
    fits = [f for _, _, f in linear_series if f]
    ok_linear = all(f[2] >= 0.98 for f in fits) if fits else None

    # ---- the turntable aim: ct-head at 512², every mode, 10 frames per second -----------------
    turntable = []
    for mode in MODES:
        t = fast(r, "ct-head", mode)
        views = [fast(r, "ct-head", mode, view=az) for az in (0, 72, 144, 216, 288)]
        views = [v for v in views if v is not None]
        turntable.append((mode, t, max(views) if views else None))
    fps_values = [1000.0 / t for _, t, _ in turntable if t]
    ok_turntable = all(f >= 10.0 for f in fps_values) if fps_values else None

    # ---- targets --------------------------------------------------------------------------
    def all_ok(values, test):
        vals = [v for v in values if v is not None]
        if not vals:
            return None, None
        return all(test(v) for v in vals), vals

    ok_ref, ref_vals = all_ok([v[2] for v in ref_ratio.values()], lambda x: x >= 50)
    ok_mode, mode_vals = all_ok([v[1] for (s, m), v in mode_ratio.items() if s in REAL and m != "dvr"],
                                lambda x: x <= 1.25)
    ok_vtk, vtk_vals = all_ok([v[2] for v in vtk_ratio.values()], lambda x: x >= 4)
    dense_fracs = [d[0] / roof_dense for d in dense.values() if d[0] and roof_dense]
    ok_dense, _ = all_ok(dense_fracs, lambda x: x >= 0.5)
    ok_mem, _ = all_ok([m[0] <= m[2] for m in memory.values()], lambda x: x)
    # A speed-up above the upper end of what the machine allows (two pinned 1-thread processes at
    # once, against the slower CPU alone) cannot come from threading: its 1-thread repetitions
    # caught a slow phase of the machine. Such a ratio is shown, not judged. The pinned rounds'
    # speed-ups are against the faster CPU at the same moment, so the rule is not theirs.
    def thread_judged(scene, ratio, mode=None):
        if (scene, mode) in thread_rounds:  # pinned at one moment: against the faster CPU
            return ratio is not None
        bound = cpu_ceiling.get(scene, {}).get("upper")
        return ratio is not None and (bound is None or ratio <= bound)

    thr_vals = [v[2] for v in thread_ratio.values() if v[2] is not None] or None
    thr_judged = [v[2] for (sc, m), v in thread_ratio.items() if thread_judged(sc, v[2], m)]
    thr_unjudged = len(thr_vals or []) - len(thr_judged)

    # Each case judged with its 95% interval (judge): met, missed, or undecided where the run's
    # own noise straddles the threshold; a target is met when all its cases are.
    ref_state = {k: judge(v[2], ref_interval.get(k), lambda x: x >= 50)
                 for k, v in ref_ratio.items()}
    mode_state = {k: judge(v[1], mode_interval.get(k), lambda x: x <= 1.25)
                  for k, v in mode_ratio.items() if k[1] != "dvr"}
    vtk_state = {k: judge(v[2], vtk_interval.get(k), lambda x: x >= 4)
                 for k, v in vtk_ratio.items()}
    dense_state = {k: judge(d[0] / roof_dense if d[0] and roof_dense else None,
                            dense_interval.get(k), lambda x: x >= 0.5) for k, d in dense.items()}
    thread_state = {k: judge(v[2], thread_interval.get(k), lambda x: x >= 1.8)
                    for k, v in thread_ratio.items() if thread_judged(k[0], v[2], k[1])}
    st_ref = target_state(ref_state.values())
    st_mode = target_state(v for (sc, _m), v in mode_state.items() if sc in REAL)
    st_vtk = target_state(vtk_state.values())
    st_dense = target_state(dense_state.values())
    st_thr = target_state(thread_state.values())

    def headline_verdict(state, states):
        counts = target_counts([s for s in states if s]) if state != "met" else ""
        return case_verdict(state) + (f", {counts}" if counts else "")

    ref_cpu_vals = [v for v in ref_cpu.values() if v]
    mode_cpu_vals = [v for (sc, m), v in mode_cpu.items() if v and sc in REAL and m != "dvr"]
    vtk_cpu_vals = [v[2] for v in vtk_cpu.values() if v[2]]

    def span(vals, digits=1):
        if not vals:
            return "n/a"
        lo, hi = fmt(min(vals), digits), fmt(max(vals), digits)
        return lo if lo == hi else f"{lo}–{hi}"

    L = []
    w = L.append
    w("# Performance")
    w("")
    w("Measured by `scripts/bench-report.sh` (Google Benchmark suite in `bench/`, VTK peer in "
      "`bench/peers/`); this page is written by `bench/report.py` from one run. Times are "
      "wall-clock medians over repetitions (`--benchmark_repetitions`, median aggregate); the "
      "reference backend renders one frame per repetition. The fast renderer renders one untimed "
      "frame first (counter `first_frame_ms`): its first frame of a scene builds the per-step "
      "caches (owner volume, macrocell bits), which later frames reuse.")
    w("")
    w(f"**How a target is judged.** Each case's ratio comes with a 95% interval from the spread "
      f"of its own repetitions in the run the ratio comes from: a percentile bootstrap of the "
      f"ratio of the two medians ({BOOTSTRAP_ROUNDS} resamples, each side's repetitions "
      f"resampled on their own, seeded by the case's name so that the same results give the "
      f"same page), or, where a run kept only its median and standard deviation, a normal "
      f"interval of the ratio's logarithm (the median's standard error taken as 1.2533 sd/√n). "
      f"A case is met when the whole interval meets the target, missed when none of it does, "
      f"and undecided when the interval straddles the threshold: this run's own noise could "
      f"then give either verdict. A target is met when all its cases are, missed when any is "
      f"missed, undecided otherwise. The interval covers the noise within one run (whose "
      f"repetitions interleave at random), not a change of the machine's speed between runs, "
      f"which on these VMs has moved the same ratio by a third; with few repetitions "
      f"(`BENCH_REPS`) the intervals are wide.")
    w("")
    if loaded == "1":
        if others:
            shared = (f"other processes took {others['others_s']:.0f} CPU-seconds during the "
                      f"{others['wall_s'] / 60:.0f}-minute run, {others['others_cpus']:.2f} of a "
                      f"CPU on average")
        else:
            shared = (f"load average {' '.join(load_start[:3]) or 'n/a'} at the start, "
                      f"{' '.join(load_end[:3]) or 'n/a'} at the end")
        w(f"> **Measured on a loaded machine.** Other jobs (compilers, test suites) shared the two "
          f"cores during this run: {shared}. Absolute times are pessimistic and "
          f"noisy; ratios of runs taken close together are more trustworthy than absolute "
          f"figures, and thread scaling is understated. CPU-time columns (all threads of the "
          f"process) are given beside wall-time ratios because they do not count waiting for a "
          f"core. Re-run `scripts/bench-report.sh` on a "
          f"quiet machine for clean numbers.")
        w("")
    w("## Headline")
    w("")
    headline_start = len(L)
    w(f"* Fast vs reference at 512², per mode, engine and ct-head: **{span(ref_vals, 1)}×** "
      f"(target ≥ 50×: {headline_verdict(st_ref, ref_state.values())}); by CPU time {span(ref_cpu_vals, 1)}×.")
    w(f"* Importance modes vs fast DVR (512², scene view): **{span(mode_vals, 2)}×** DVR's time "
      f"(target ≤ 1.25×: {headline_verdict(st_mode, [v for (sc, _m), v in mode_state.items() if sc in REAL])}); by CPU time {span(mode_cpu_vals, 2)}×.")
    if vtk_vals:
        w(f"* Fast DVR vs VTK {vtk.get('engine', vtk.get('ct-head', {})).get('vtk', '9')} "
          f"vtkFixedPointVolumeRayCastMapper (512², 2 threads): VTK time / fast time = "
          f"**{span(vtk_vals, 2)}×** (above 1: fast is faster; target ≥ 4×: {headline_verdict(st_vtk, vtk_state.values())}); "
          f"by CPU time {span(vtk_cpu_vals, 2)}×. The two images look alike (same view, "
          f"same transfer function and lighting; the check is under \"Fast DVR vs VTK\"): " + ", ".join(
              f"{scene} " + {True: "yes", False: "**no**", None: "not checked"}[
                  images_alike((vtk.get(scene) or {}).get("likeness"))]
              for scene in REAL if scene in vtk) + ".")
    else:
        w("* Fast DVR vs VTK: not measured (python3-vtk9 or xvfb missing).")
    w(f"* Dense case vs Highway roofline: **{span([100 * f for f in dense_fracs], 0)}%** "
      f"(target ≥ 50%: {headline_verdict(st_dense, dense_state.values())}).")
    if memory:
        w("* Peak memory vs 1.5 × raw volume + 64 MiB: " + ", ".join(
            f"{s} {fmt(m[0], 0)} MiB of {fmt(m[2], 0)} allowed"
            + (f" ({fmt(m[0] - m[3], 0)} MiB above the {fmt(m[3], 0)} MiB process baseline)"
               if m[3] is not None else "") for s, m in memory.items())
          + f": whole process {verdict(ok_mem)}"
          + (f"; what the scene and rendering add (above the baseline of executable and shared "
             f"libraries) {verdict(all(m[0] - m[3] <= m[2] for m in memory.values()))}"
             if all(m[3] is not None for m in memory.values()) else "")
          + ".")
    ceiling_note = ""
    if cpu_ceiling:
        ceilings = [c["ceiling"] for c in cpu_ceiling.values()]
        ceiling_note = (f"; what this machine allowed, two pinned 1-thread processes of the same "
                        f"DVR frames at once against the faster CPU alone: **{span(ceilings, 2)}×**"
                        + (" (below the target: no threading could meet it on this run's CPUs)"
                           if max(ceilings) < 1.8 else ""))
    unjudged_note = (f"; {thr_unjudged} of {thr_unjudged + len(thr_judged)} above what the "
                     f"machine allows, not judged" if thr_unjudged else "")
    pinned_note = " (pinned, at one moment)" if thread_rounds else ""
    if thread_rounds:
        ps = thread_rounds.values()
        capacity_note = (f"; the two CPUs' speeds allowed at most "
                         f"{span([p['allowed'] for p in ps], 2)}× against the faster, and the "
                         f"2-thread frames got {span([100 * p['capacity'] for p in ps], 0)}% of "
                         f"the two CPUs' capacity")
    else:
        capacity_note = ""
    w(f"* 1 → 2 threads{pinned_note}: **{span(thr_vals, 2)}×** (target ≥ 1.8×: {headline_verdict(st_thr, thread_state.values())}"
      f"{unjudged_note}){capacity_note if thread_rounds else ceiling_note}.")
    if fits:
        w(f"* Time against samples taken: straight-line fits with R² "
          f"**{span([f[2] for f in fits], 3)}** over {len(fits)} series (linear, taken as "
          f"R² ≥ 0.98: {verdict(ok_linear)}).")
    if fps_values:
        w(f"* ct-head turntable at 512², 2 threads: **{span(fps_values, 1)}** frames per second "
          f"over the six modes (aim ≥ 10: {verdict(ok_turntable)}).")
    headline = L[headline_start:]
    w("")

    w("## Machine")
    w("")
    w(f"* CPU: {model.group(1).strip() if model else 'unknown'}; {cpus.group(1) if cpus else '?'} "
      f"logical CPUs; SIMD flags: {', '.join(simd) or 'none found'}.")
    if roof:
        w(f"* Highway target chosen at run time: {next(iter(roof.values()))[1] or 'n/a'}.")
    w(f"* Run started {stamp:%Y-%m-%d %H:%M} UTC; load average at start "
      f"{' '.join(load_start[:3]) or 'n/a'}, at end {' '.join(load_end[:3]) or 'n/a'}.")
    if others:
        waited = (f" The run began after {quiet_wait[0]} s of waiting for both CPUs to be busy "
                  f"less than a tenth of 5 s" if quiet_wait else "")
        if quiet_wait and len(quiet_wait) == 3 and int(quiet_wait[1]) * 10 >= int(quiet_wait[2]):
            waited += " (they never were: it began at the wait's limit)"
        w(f"* Other processes: {others['others_s']:.1f} CPU-seconds during the "
          f"{others['wall_s'] / 60:.1f}-minute run ({others['others_cpus']:.3f} of a CPU on "
          f"average; the run's own processes took {others['ours_s']:.0f} CPU-seconds, the "
          f"hypervisor {others['steal_s']:.1f} s of steal). The machine counts as loaded above "
          f"{LOADED_OTHER_CPUS} of a CPU.{waited + '.' if waited else ''}")
    w("")

    w("## Fast vs reference, per mode (512², scene view, 2 threads)")
    w("")
    w("Ratio = median reference ms / median fast ms, both from one run whose repetitions "
      "interleave the two backends at random (the fast column is that run's, so it may differ "
      "from the core runs' figures in the other tables). Target: ≥ 50× for every mode on both "
      "scenes.")
    w("")
    w("| scene | mode | reference ms | fast ms | ratio | 95% interval | target | ratio of CPU time |")
    w("|---|---|---:|---:|---:|---:|---|---:|")
    for (scene, mode), (ref, f, ratio) in ref_ratio.items():
        w(f"| {scene} | {mode} | {fmt(ref, 0)} | {fmt(f)} | {fmt(ratio)}× | "
          f"{fmt_interval(ref_interval.get((scene, mode)))} | "
          f"{case_verdict(ref_state[(scene, mode)])} | {fmt(ref_cpu[(scene, mode)])}× |")
    w("")

    w("## Importance modes vs DVR (fast backend, 512², 2 threads)")
    w("")
    w("Time of each mode over fast DVR's time on the same scene and view. Target: ≤ 1.25×. The "
      "last column is the worst ratio over the five fixed azimuths (0, 72, 144, 216, 288°).")
    w("")
    w("| scene | mode | fast ms | / DVR (scene view) | 95% interval | target | CPU time / DVR's | "
      "worst / DVR over 5 views |")
    w("|---|---|---:|---:|---:|---|---:|---:|")
    for (scene, mode), (f, ratio) in mode_ratio.items():
        worst = view_ratio.get((scene, mode), (None, None))[1]
        dvr_row = mode == "dvr"
        w(f"| {scene} | {mode} | {fmt(f)} | {fmt(ratio, 2)}× | "
          f"{'' if dvr_row else fmt_interval(mode_interval.get((scene, mode)), 2)} | "
          f"{'' if dvr_row else case_verdict(mode_state.get((scene, mode)))} | "
          f"{fmt(mode_cpu[(scene, mode)], 2)}× | {fmt(worst, 2)}{'×' if worst else ''} |")
    w("")

    w("## Viewpoints (fast, 512², 2 threads, ms)")
    w("")
    w("Sweeps (views, schemes, image and volume sizes) ran with one repetition after the core "
      "runs, at a different machine load: compare them within a table, not with the core "
      "tables. Modes without figures were not in the sweep (`BENCH_SWEEP_MODES='[^/]*'` runs "
      "all six).")
    w("")
    w("| scene | mode | az 0 | az 72 | az 144 | az 216 | az 288 |")
    w("|---|---|---:|---:|---:|---:|---:|")
    for (scene, mode), (per_view, _) in view_ratio.items():
        w(f"| {scene} | {mode} | " + " | ".join(fmt(x) for x in per_view) + " |")
    w("")

    w("## Sparseness schemes (fast, scene's mode, 512², 2 threads)")
    w("")
    w("Every object given the scheme (\"scene\" = the example's own settings).")
    w("")
    w("| scene | mode | scene | opacity | screen-door | thinning | style |")
    w("|---|---|---:|---:|---:|---:|---:|")
    for scene in REAL:
        mode = SCENE_MODE[scene]
        cells = [fmt(fast(r, scene, mode, scheme=s))
                 for s in ("scene", "opacity", "screen-door", "thinning", "style")]
        w(f"| {scene} | {mode} | " + " | ".join(cells) + " |")
    w("")

    w("## Fast DVR vs VTK fixed-point ray casting (512², 2 threads)")
    w("")
    w("The peer (`bench/peers/vtk_peer.py`) renders the same volume with the union of the "
      "scene's transfer-function points (VTK has no per-object regions), the same camera, "
      "sample distance, opacity unit distance and Phong coefficients, through "
      "vtkFixedPointVolumeRayCastMapper with 2 threads under Xvfb. Target: fast ≥ 4× faster."
      + (" The peer ran in rounds that alternate with the fast backend's same DVR frames (2 "
         "threads, same view), so that a drift of the machine's speed between rounds lands on "
         "both: the fast column is those frames' median, and may differ from the core runs' "
         "figure in the other tables. The host's slow phases need not slow the two programs "
         "alike, so the ratio still moves between runs. Frames per side: "
         + ", ".join(f"{s} {vtk[s].get('frame_count', 'n/a')} VTK, {peer_fast[s][2]} fast"
                     for s in REAL if s in vtk and s in peer_fast) + "."
         if peer_fast else ""))
    w("")
    w("| scene | VTK median ms | fast DVR ms | VTK / fast | 95% interval | target | VTK CPU ms | "
      "fast CPU ms | CPU ratio |")
    w("|---|---:|---:|---:|---:|---|---:|---:|---:|")
    for scene, (v, f, ratio) in vtk_ratio.items():
        vc, fc, rc = vtk_cpu[scene]
        w(f"| {scene} | {fmt(v)} | {fmt(f)} | {fmt(ratio)}× | "
          f"{fmt_interval(vtk_interval.get(scene), 2)} | {case_verdict(vtk_state[scene])} | "
          f"{fmt(vc)} | {fmt(fc)} | {fmt(rc)}× |")
    w("")
    w("**Do the two images look alike?** The times compare like work only if both programs "
      "render the same view of the same volume. The peer compares its last frame with "
      "`idvr render --mode dvr` of the same scene at 512² (`--like`): the coverage overlap "
      "(pixels of linear luminance above 0.02 in both, over those above it in either) and the "
      "correlation and mean difference of linear luminance over the pixels either covers "
      "(idvr's PNG is sRGB-encoded and decoded for this; VTK's frame holds its values as "
      "computed). The same figures for idvr's image mirrored left to right, a wrong image of the "
      "same content, show that the check separates a right view from a wrong one. Taken as "
      "alike: overlap ≥ 0.95 and correlation ≥ 0.85, the mirrored correlation at least 0.3 "
      "lower, and a mean absolute luminance difference of at most 0.1 (the same brightness: "
      "the same transfer function, opacity correction and lighting).")
    w("")
    w("| scene | coverage overlap | luminance correlation | mean abs luminance difference | "
      "mirrored: overlap | mirrored: correlation | alike? |")
    w("|---|---:|---:|---:|---:|---:|---|")
    sides = []
    for scene in REAL:
        like = (vtk.get(scene) or {}).get("likeness")
        if not like:
            w(f"| {scene} | n/a | n/a | n/a | n/a | n/a | not checked |")
            continue
        iou, corr = like.get("coverage_iou"), like.get("luminance_correlation")
        miou, mcorr = like.get("mirrored_coverage_iou"), like.get("mirrored_luminance_correlation")
        ok = images_alike(like)
        f3 = lambda v: "n/a" if v is None else f"{v:.3f}"
        w(f"| {scene} | {f3(iou)} | {f3(corr)} | {f3(like.get('mean_abs_luminance_difference'))} | "
          f"{f3(miou)} | {f3(mcorr)} | {'yes' if ok else '**no**'} |")
        side = os.path.join(args.results, f"peer-side-{scene}.png")
        if os.path.exists(side):
            shutil.copyfile(side, os.path.join(images, f"peer-{scene}.png"))
            sides.append(scene)
    w("")
    for scene in sides:
        w(f"![{scene}: idvr (left) and VTK (right), the same view and transfer function]"
          f"(images/peer-{scene}.png)")
        w("")
    w("In the side-by-side images both halves are sRGB-encoded, VTK's frame by the peer for "
      "the picture only, as idvr's PNG is. Caveat: VTK's fixed-point mapper "
      "works in 15-bit fixed point with quantised (encoded) gradient directions and shading "
      "tables, so it does less arithmetic per sample than idvr's float pipeline with "
      "central-difference gradients; the comparison is of like images, not identical "
      "algorithms. Up to the 11:31 UTC run of December 15 the peer lit the volume with the light VTK's renderer makes "
      "by itself, whose ambient colour is black, so VTK left out the ambient term k_a = 0.3 of "
      "every shaded sample: its frames came out at about 0.6 of idvr's linear luminance (mean "
      "difference 0.18–0.19; with shading off in both the difference was 0.015). The peer now "
      "adds a white headlight with a white ambient colour, the model's light (section 5 of "
      "docs/model.md); the mean difference is about 0.04. The time per frame did not move beyond "
      "the noise (VTK's shading tables are built per frame whatever the light; medians of 4 "
      "alternating runs of 7 frames: ct-head 320 → 326 ms, engine 255 → 255 ms). "
      "Until December 15 the peer rendered `engine` mirrored (VTK 9.1's "
      "vtkPNGReader puts a slice's top row at the largest y whatever `SetFileLowerLeft` says; "
      "the peer now flips it back), so engine's VTK figures before then are of another view: "
      "that mirrored frame scores overlap 0.889 and correlation 0.202 against idvr's image, "
      "not alike by this check.")
    w("")

    w("## Roofline and the dense case")
    w("")
    w("`bench/bench_roofline.cpp`: Highway (`foreach_target`, `HWY_DYNAMIC_DISPATCH`), per lane a "
      "trilinear sample (eight 32-bit gathers from a padded float volume) and an RGBA "
      "transfer-function lookup (four gathers from 256-entry tables), no branches, over 2²⁰ "
      "random-but-fixed positions, one thread. The dense case is the fast backend's DVR with "
      "`FastOptions::emptySpaceSkipping = false` and early termination at opacity 1 (render "
      "setting `earlyTermination = 1.0`; a ray whose opacity rounds to exactly 1 still stops), "
      "one thread, 512². The renderer gathers the voxels in their own type (masking a 32-bit "
      "gather), computes central-difference gradients (8 more gathers per vector with "
      "opacity in the interior, 12–16 near the faces), shading, compositing and object membership per sample, so 100% is out of "
      "reach by construction; the target is 50%. The target is judged against the best "
      "(cache-resident, 64³) roofline: the 256³ kernel's random positions miss the caches, "
      "while the renderer's rays walk coherently through the volume.")
    if roof_dense_beside:
        w("")
        w("The dense frames ran in one process with the 64³ roofline kernel, the repetitions of "
          "the two interleaved at random, and the fraction is over that run's roofline median: "
          "the machine's speed moved the roofline alone from 114 to 165 M samples/s between runs "
          "of the same code, which decided the verdict before December 15.")
    w("")
    w("Both rates are per CPU second of one thread.")
    w("")
    w("| kernel | samples/s |")
    w("|---|---:|")
    for side, (rate, label) in roof.items():
        w(f"| roofline, {side}³ volume ({label}) | {fmt(rate / 1e6 if rate else None)} M |")
    if roof_dense_beside:
        w(f"| roofline, 64³ volume, interleaved with the dense frames | "
          f"{fmt(roof_dense / 1e6)} M |")
    best_name = "interleaved roofline" if roof_dense_beside else "best roofline"
    for scene, (rate, samples, ms) in dense.items():
        frac = rate / roof_dense if rate and roof_dense else None
        big = roof.get(256, (None, ""))[0]
        frac_big = rate / big if rate and big else None
        w(f"| fast dense DVR, {scene} ({fmt(samples / 1e6 if samples else None)} M samples, "
          f"{fmt(ms)} ms wall) | {fmt(rate / 1e6 if rate else None)} M = "
          f"{fmt(100 * frac if frac else None, 0)}% of the {best_name} "
          f"({fmt(100 * frac_big if frac_big else None, 0)}% of the 256³ one)"
          + (f"; 95% interval {fmt_interval(tuple(100 * x for x in dense_interval[scene]), 0, '%')}"
             if dense_interval.get(scene) else "")
          + (f": {case_verdict(dense_state.get(scene))}" if dense_state.get(scene) else "")
          + " |")
    w("")

    w("## Peak memory")
    w("")
    w("One process per scene renders DVR, aimc-image and vpimc at 512² (2 threads); peak = `ru_maxrss` of "
      "that process (it includes the executable, its ITK/Embree/TBB libraries and the volume "
      "as read). Target: ≤ 1.5 × raw volume bytes + 64 MiB. OpenImageIO is a module loaded "
      "on the first image file read (`common/src/image_library.hpp`): the benchmarks write no "
      "image, and PNG slice stacks (engine) are read with libpng (`common/src/png_slice.hpp`), "
      "so no scene here loads it (a TIFF stack would, with ~260 shared libraries, about "
      "100 MiB resident).")
    w("")
    w("The baseline is the process's high-water mark before any scene is loaded (executable and "
      "shared libraries); \"above baseline\" is what loading the scene and rendering added.")
    w("")
    w("| scene | raw volumes MiB | baseline MiB | peak RSS MiB | above baseline | allowed MiB | target | above baseline ≤ 1.5 × raw + 64? |")
    w("|---|---:|---:|---:|---:|---:|---|---|")
    for scene, (peak, raw, allowed, base) in memory.items():
        extra = peak - base if base is not None else None
        w(f"| {scene} | {fmt(raw)} | {fmt(base)} | {fmt(peak)} | {fmt(extra)} | {fmt(allowed)} | "
          f"{verdict(peak <= allowed)} | {verdict(None if extra is None else extra <= allowed)} |")
    w("")
    if memory_by_mode:
        w("The same process's high-water mark after each mode's frames, in the order they ran. "
          "VPImC keeps the occluders' float RGBA per pixel (16 B, 4 MiB at 512²) until Eq. 3's "
          "image-wide average is known, on top of the 4 MiB float image every mode writes (where "
          "the rest's colour waits meanwhile): the target's \"beyond the image\" leaves both "
          "out, these columns do not. Modes with a "
          "footprint pass also hold the Embree hulls of the bounded objects (docs/fast.md).")
        w("")
        w("| scene | " + " | ".join(f"after {m} MiB" for m in ["dvr", "aimc-image", "vpimc"]) + " | allowed MiB |")
        w("|---|---:|---:|---:|---:|")
        for scene, modes in memory_by_mode.items():
            w(f"| {scene} | " + " | ".join(fmt(modes.get(m)) for m in ["dvr", "aimc-image", "vpimc"])
              + f" | {fmt(memory[scene][2])} |")
        w("")

    w("## Threads (fast, 512², scene view)")
    w("")
    w("Speed-up = 1-thread ms / 2-thread ms. Target: ≥ 1.8×. "
      + ("Where a case has no pinned rounds (below), a" if thread_rounds else "A")
      + " speed-up above the upper end of what the machine allows (the table below: two pinned "
      "1-thread processes at once, against the slower CPU alone) cannot come from threading: "
      "its 1-thread repetitions caught a slow phase of the machine, so it is shown and not "
      "judged.")
    w("")
    if thread_rounds:
        reps = sorted({len(p["speed_ups"]) for p in thread_rounds.values()})
        rounds = sorted({p["rounds"] for p in thread_rounds.values()})
        w(f"**Measured at one moment.** The two vCPUs of these VMs can run at different speeds "
          f"for minutes, one half again as slow as the other, and each one's speed moves over "
          f"tens of seconds: in the core run of 07:00 UTC on December 16, ct-head DVR's 1-thread "
          f"repetitions came out at either 410 or 620 ms, depending on when they ran and on "
          f"which CPU the scheduler put them. So the speed-ups judged here come from a run of "
          f"their own (`idvr_bench --benchmark_filter='^threads/'`): after one untimed frame of "
          f"each kind, rounds of three frames back to back, in rotating order: 1 thread pinned "
          f"to CPU 0, 1 thread pinned to CPU 1, 2 threads. Per round, the speed-up is the "
          f"faster CPU's 1-thread time over the 2-thread time (the target's hardest reading); "
          f"two CPUs of those speeds allow at most 1 + t_fast / t_slow against the faster; and "
          f"the share of capacity is 1 / (1/t_0 + 1/t_1) over the 2-thread time (100%: the two "
          f"threads got all that the two CPUs gave alone). Each repetition keeps the medians "
          f"over its rounds; the columns are medians over {'/'.join(map(str, reps))} "
          f"repetitions ({'/'.join(map(str, rounds))} rounds per case), the interval a "
          f"bootstrap of the speed-up's median. The last column is the core runs' speed-up "
          f"(medians of randomly interleaved, unpinned repetitions), shown and not judged.")
        w("")
        w("| scene | mode | 1 thread ms (faster CPU) | 2 threads ms | speed-up | 95% interval | "
          "target | 1 thread on CPU 0 / CPU 1 ms | the CPUs allow at most | of capacity | "
          "core runs' speed-up |")
        w("|---|---|---:|---:|---:|---:|---|---:|---:|---:|---:|")
    else:
        w("| scene | mode | 1 thread ms | 2 threads ms | speed-up | 95% interval | target | "
          "core runs' speed-up |")
        w("|---|---|---:|---:|---:|---:|---|---:|")
    for (scene, mode), (t1, t2, ratio) in thread_ratio.items():
        if ratio is not None and not thread_judged(scene, ratio, mode):
            judged = f"not judged (above {fmt(cpu_ceiling[scene]['upper'], 2)}×)"
        else:
            judged = case_verdict(thread_state.get((scene, mode)))
        core = thread_core.get((scene, mode), (None, None, None))[2]
        p = thread_rounds.get((scene, mode))
        pinned_cells = ""
        if thread_rounds:
            pinned_cells = (f"{fmt(p['cpu0'])} / {fmt(p['cpu1'])} | {fmt(p['allowed'], 2)}× | "
                            f"{100 * p['capacity']:.0f}% | " if p else "n/a | n/a | n/a | ")
        w(f"| {scene} | {mode} | {fmt(t1)} | {fmt(t2)} | {fmt(ratio, 2)}× | "
          f"{fmt_interval(thread_interval.get((scene, mode)), 2)} | {judged} | {pinned_cells}"
          f"{fmt(core, 2) + '×' if core else 'n/a'} |")
    w("")
    if cpu_ceiling:
        w("**What the machine allows.** The same 1-thread DVR frames (512², scene view), pinned "
          "with `taskset`: alone on CPU 0, alone on CPU 1, then in two processes on CPU 0 and "
          "CPU 1 at once, in alternating rounds (medians over every round's frames). The two "
          "processes share nothing (no tiles, no renderer caches, no synchronisation), so their "
          "combined rate 1/t_both,0 + 1/t_both,1 over one CPU's rate alone is the most that any "
          "threading of this work can gain on these two CPUs. The two CPUs of these VMs are not "
          "always equally fast, and which is the slower changes from run to run"
          + ("; the core runs' 1-thread frames (the last column above) ran on whichever CPU the "
             "scheduler chose, at other moments than these. " if thread_rounds else
             "; the 1-thread frames above ran on whichever CPU the scheduler chose. ")
          + "Against the faster CPU alone the combined rate is the ceiling of the speed-up; "
          "against the slower, its upper end.")
        w("")
        w("| scene | CPU 0 alone ms | CPU 1 alone ms | CPU 0 with CPU 1 busy ms | CPU 1 with CPU 0 "
          "busy ms | ceiling (vs faster CPU) | upper end (vs slower) | renderer's DVR speed-up |")
        w("|---|---:|---:|---:|---:|---:|---:|---:|")
        for scene, c in cpu_ceiling.items():
            own = thread_ratio.get((scene, "dvr"), (None, None, None))[2]
            w(f"| {scene} | {fmt(c['alone'][0])} | {fmt(c['alone'][1])} | {fmt(c['both'][0])} | "
              f"{fmt(c['both'][1])} | {fmt(c['ceiling'], 2)}× | {fmt(c['upper'], 2)}× | "
              + (f"{fmt(own, 2)}×" if own else "n/a") + " |")
        w("")

    if linear_series:
        w("## Time against samples taken")
        w("")
        w("Least-squares line ms = a + b · samples through each series of frames that differ "
          "only in how many samples they take (the volume's size under dense DVR, where every "
          "lattice point inside the volume is classified; the image's size on the real scenes, "
          "4× the rays per step). The intercept a is what does not grow with samples; b is the "
          "marginal cost. The 512² points come from the core runs, the 256² and 1024² ones from "
          "the size sweep minutes later, at whatever load the machine then had. Target: time "
          "linear in samples, taken as R² ≥ 0.98.")
        w("")
        w("| series | points (samples M: ms) | a ms | b ms per M samples | R² | target |")
        w("|---|---|---:|---:|---:|---|")
        for title, pts, f in linear_series:
            cells = ", ".join(f"{label} {fmt(n / 1e6, 2)}: {fmt(ms)}" for label, n, ms in pts)
            if f:
                w(f"| {title} | {cells} | {fmt(f[0])} | {fmt(f[1], 2)} | {f[2]:.3f} | "
                  f"{verdict(f[2] >= 0.98)} |")
            else:
                w(f"| {title} | {cells or 'n/a'} | n/a | n/a | n/a | n/a |")
        w("")

    if fps_values:
        w("## Turntable aim: ct-head at 512²")
        w("")
        w("Frames per second = 1000 / median ms per frame (2 threads, caches built: a turntable "
          "renders one time step from many views, and the first frame's per-step caches serve "
          "them all). The aim: ≥ 10 frames per second in every mode. The slowest view is over "
          "the five fixed azimuths, for the modes the view sweep ran.")
        w("")
        w("| mode | ms (scene view) | frames/s | slowest of 5 views ms | frames/s there | aim |")
        w("|---|---:|---:|---:|---:|---|")
        for mode, t, worst in turntable:
            fps = 1000.0 / t if t else None
            wfps = 1000.0 / worst if worst else None
            w(f"| {mode} | {fmt(t)} | {fmt(fps)} | {fmt(worst)} | {fmt(wfps)} | "
              f"{verdict(None if fps is None else fps >= 10.0)} |")
        w("")

    # ---- counters of the main runs ----------------------------------------------------------
    w("## Counters (fast, 512², scene view, 2 threads)")
    w("")
    w("Per frame, from `RenderStats`: samples classified; lattice points skipped by empty-space "
      "skipping; rays stopped by early termination, and the samples they never reached (each such "
      "ray's lattice points inside the grid after the sample that stopped it; – where the run "
      "predates the counter).")
    w("")
    w("| scene | mode | ms | footprint ms | rays/s | samples/s | samples | skipped | terminated early "
      "| skipped by termination |")
    w("|---|---|---:|---:|---:|---:|---:|---:|---:|---:|")
    def after_termination(c):
        after = c.get("samples_after_termination")
        return "–" if after is None else f"{fmt(after / 1e6, 2)} M"

    for scene in REAL + ["spheres-256"]:
        for mode in MODES:
            run = r.find(FAST, scene=scene, backend="fast", mode=mode, scheme="scene",
                         size=512, view="scene", threads=2, opt="default")
            if not run or run.get("error"):
                continue
            c = run["counters"]
            w(f"| {scene} | {mode} | {fmt(run['time_ms'])} | {fmt(c.get('footprint_ms'), 2)} | "
              f"{fmt(c.get('rays_per_s', 0) / 1e6)} M | {fmt(c.get('samples_per_s', 0) / 1e6)} M | "
              f"{fmt(c.get('samples', 0) / 1e6, 2)} M | {fmt(c.get('samples_skipped', 0) / 1e6, 2)} M | "
              f"{fmt(c.get('rays_terminated_early', 0) / 1e3)} k | "
              f"{after_termination(c)} |")
    w("")

    # ---- what bounds the missed targets ------------------------------------------------------
    kernel_rows, kernel_over = [], []  # the kernel's own cost (below), also for the README
    def counters(scene, mode):
        run = r.find(FAST, scene=scene, backend="fast", mode=mode, scheme="scene", size=512,
                     view="scene", threads=2, opt="default")
        return run["counters"] if run and not run.get("error") else None

    if roof_best:
        w("## What bounds the missed targets")
        w("")
        w("Three bounds, computed from this run's own figures, separate what the model and the "
          "machine forbid from what the implementation still costs.")
        w("")
        w(f"**The roofline bound.** A frame classifies at least the samples it composites (the "
          f"`samples` counter), and no sample can cost less than one lane of the roofline kernel "
          f"(a trilinear sample and a TF lookup, no gradient, no shading, no membership, no "
          f"control flow: {fmt(roof_best / 1e6, 0)} M samples/s per core here). So a frame on 2 "
          f"cores takes at least samples / (2 × {fmt(roof_best / 1e6, 0)} M/s). The columns "
          f"give that bound, how many times it the measured frame takes, and the ratios to the "
          f"reference and to VTK that a frame *at* the bound would reach. Where the last two "
          f"columns clear the targets (50×, 4×), the machine does not forbid them: the gap is "
          f"the fast backend's own cost per sample (the exact walk, phases A and C, the "
          f"gradient and shading that the roofline leaves out; see the profile below).")
        w("")
        w("| scene | mode | samples | bound ms | fast ms | fast / bound | reference / bound | "
          "VTK / bound |")
        w("|---|---|---:|---:|---:|---:|---:|---:|")
        for scene in REAL:
            for mode in MODES:
                c = counters(scene, mode)
                if not c or not c.get("samples"):
                    continue
                bound = c["samples"] / (2.0 * roof_best) * 1000.0
                ref, f, _ = ref_ratio[(scene, mode)]
                v = vtk_ratio[scene][0] if mode == "dvr" else None
                w(f"| {scene} | {mode} | {fmt(c['samples'] / 1e6, 2)} M | {fmt(bound)} | {fmt(f)} | "
                  f"{fmt(f / bound if f else None)}× | "
                  f"{fmt(ref / bound if ref else None)}× | "
                  f"{(fmt(v / bound) + '×') if v else '–'} |")
        w("")
        if gather_ns.get(32) and gather_ns.get(64):
            g32, lanes32 = gather_ns[32]
            g64, lanes64 = gather_ns[64]
            w(f"**The gathers' price.** `gather/bits:32` and `gather/bits:64` time one gather "
              f"instruction from a table that stays in L1: {fmt(g32, 2)} ns for {fmt(lanes32, 0)} "
              f"32-bit elements, {fmt(g64, 2)} ns for {fmt(lanes64, 0)} 64-bit ones. A gather "
              f"costs per instruction here, not per element, so one instruction brings at most "
              f"64 bytes, whatever the element size. A shaded sample in the grid's interior reads "
              f"32 voxels: the rows x0 − 1 .. x0 + 2 through its four (y, z) corners (16 voxels, "
              f"the value and the x differences) and the pairs x0, x0 + 1 of the eight rows at "
              f"y0 − 1, y0 + 2 and z0 − 1, z0 + 2 (16 voxels, the y and z differences). In 16 bits "
              f"that is 64 bytes, so a vector of 16 shaded samples needs at least 16 gathers, "
              f"which is what the kernel issues (8 of 64-bit row words, 8 of 32-bit pairs). In "
              f"8 bits a row of four voxels is one 32-bit word, and no two of the twelve rows "
              f"share a word, so 12. The table prices the composited samples' gathers as if "
              f"each were in a shaded vector, on 2 cores, against the time the 4× VTK and 50× "
              f"reference targets leave for the whole DVR frame. The kernel's arithmetic "
              f"(trilinear weights, the transfer function, opacity correction, normalisation, "
              f"Blinn–Phong) costs about as much again (docs/fast.md, \"The kernel's floor\").")
            w("")
            w("| scene | voxels | gathers per 16 shaded samples | their time, ms (2 cores) | "
              "4× VTK leaves ms | 50× reference leaves ms |")
            w("|---|---|---:|---:|---:|---:|")
            for scene, kind, per16, ns in (("engine", "8-bit", 12, 12 * g32),
                                           ("ct-head", "16-bit", 16, 8 * g64 + 8 * g32)):
                c = counters(scene, "dvr")
                if not c or not c.get("samples"):
                    continue
                gather_ms = c["samples"] / 16.0 * ns / 2.0 / 1e6
                v = vtk_ratio[scene][0]
                ref = ref_ratio[(scene, "dvr")][0]
                w(f"| {scene} | {kind} | {per16} | {fmt(gather_ms)} | "
                  f"{fmt(v / 4.0 if v else None)} | {fmt(ref / 50.0 if ref else None)} |")
            w("")
        # The kernel's cost: frames whose kernel calls each run twice, interleaved with the
        # default frames in the core run. As a share of the frame, so that it carries over to the
        # frames of the reference's and the peer's runs, which the targets compare.
        for scene in REAL:
            for mode in MODES:
                core = dict(scene=scene, backend="fast", mode=mode, scheme="scene", size=512,
                            view="scene", threads=2)
                # Both from the kernel run, whose repetitions interleave the two.
                run1 = r.find(["fast-kernel"], opt="default", **core)
                run2 = r.find(["fast-kernel"], opt="kernel-twice", **core)
                if not run1 or not run2 or run1.get("error") or run2.get("error"):
                    continue
                once, twice = run1["time_ms"], run2["time_ms"]
                share = max(0.0, (twice - once) / once)
                # The share's standard error from the two medians' (None without spreads).
                e1, e2 = median_error(run1), median_error(run2)
                share_error = (twice / once) * math.hypot(e1 / once, e2 / twice) \
                    if e1 is not None and e2 is not None else None
                ref, f_ref, _ = ref_ratio[(scene, mode)]
                v, f_peer, _ = vtk_ratio[scene] if mode == "dvr" else (None, None, None)
                row = {"scene": scene, "mode": mode, "once": once, "twice": twice,
                       "share": share, "error": share_error,
                       "ref_budget": ref / 50.0 if ref else None, "ref_frame": f_ref,
                       "vtk_budget": v / 4.0 if v else None, "vtk_frame": f_peer}
                kernel_rows.append(row)
                # Over only where even the share less two standard errors is: these machines'
                # frames scatter by 10% from one repetition to the next.
                for target, budget, frame in (("50× the reference", row["ref_budget"], f_ref),
                                              ("4× VTK", row["vtk_budget"], f_peer)):
                    if budget and frame and share_error is not None and \
                            (share - 2.0 * share_error) * frame > budget:
                        kernel_over.append(f"{scene} {mode} against {target}")
        if kernel_rows:
            w("**The kernel's own cost.** A run of its own renders every frame of the table "
              "below as it is and with each call of the SIMD kernel made twice (`opt:kernel-twice`, "
              "`FastOptions::kernelPasses = 2`; the image is the same), the repetitions of the two "
              "interleaved at random, each of several frames (the fast ms column is this run's). "
              "The extra time is what the kernel costs: "
              "the repeated call finds its inputs and voxels in the caches, so the first call "
              "costs at least as much. As a share of the frame it carries over to the frames of "
              "the reference's run and of the peer's rounds, against the time each target leaves "
              "for the whole frame (reference / 50, VTK / 4). Where the kernel's part alone is "
              "over that time, the target cannot be met without a cheaper kernel, whatever the "
              "walk, phases A and C and the footprint pass cost.")
            w("")
            w("| scene | mode | fast ms | with the kernel twice | kernel share (± standard error) "
              "| 50× reference leaves ms | the kernel there ms | 4× VTK leaves ms | the kernel "
              "there ms |")
            w("|---|---|---:|---:|---:|---:|---:|---:|---:|")
            for row in kernel_rows:
                def there(frame, budget):
                    if not frame or not budget:
                        return "–"
                    kernel = row["share"] * frame
                    text = fmt(kernel)
                    if row["error"] is not None:
                        text += f" ± {fmt(row['error'] * frame)}"
                    return text
                error = f" ± {100 * row['error']:.0f}" if row["error"] is not None else ""
                w(f"| {row['scene']} | {row['mode']} | {fmt(row['once'])} | {fmt(row['twice'])} | "
                  f"{100 * row['share']:.0f}%{error} | {fmt(row['ref_budget'])} | "
                  f"{there(row['ref_frame'], row['ref_budget'])} | "
                  f"{fmt(row['vtk_budget']) if row['vtk_budget'] else '–'} | "
                  f"{there(row['vtk_frame'], row['vtk_budget'])} |")
            w("")
            w("The kernel alone takes more than the target leaves, by more than two standard "
              "errors: " + ("; ".join(kernel_over) if kernel_over else "in no case of this run")
              + ". Where it takes most of that time, the rest of the frame (the walk, phases A "
              "and C, the footprint pass) would have to cost almost nothing.")
            w("")
        w("**The samples of the modes.** An importance mode shows what DVR hides, so it "
          "composites samples behind the point where DVR's rays terminate, and it runs a "
          "footprint pass (first and last depths, Eq. 2 levels, the distance transform) that DVR "
          "does not. Both are the model's. Where a mode composites more than 1.25× DVR's "
          "samples, the ≤ 1.25× target asks it to take each sample more cheaply than DVR does, "
          "with the footprint pass on top; this is not a strict bound (a frame's time is not "
          "only its samples: engine vpimc composites 2.2× DVR's samples in well under 2.2× the "
          "time), but no pass can remove those samples. Where it composites fewer, what is left "
          "over is the footprint pass and the per-sample rules.")
        w("")
        w("The column \"without the footprint pass\" is (mode ms − footprint ms) / DVR ms: what "
          "the mode would cost if its footprint pass and 2D maps were free, so how much of the "
          "excess is the render pass's own (more samples, the per-sample rules).")
        w("")
        w("| scene | mode | samples / DVR's | footprint ms / DVR ms | time / DVR | "
          "without the footprint pass | what the excess is |")
        w("|---|---|---:|---:|---:|---:|---|")
        for scene in REAL + ["spheres-256"]:
            base = counters(scene, "dvr")
            dvr_ms = fast(r, scene, "dvr")
            if not base or not base.get("samples") or not dvr_ms:
                continue
            for mode in MODES[1:]:
                c = counters(scene, mode)
                if not c:
                    continue
                ratio = c.get("samples", 0) / base["samples"]
                fp = c.get("footprint_ms", 0.0) / dvr_ms
                t = mode_ratio[(scene, mode)][1]
                rest = None if t is None else t - fp
                if t is not None and t <= 1.25:
                    answer = "met"
                elif rest is not None and rest <= 1.25:
                    answer = "missed by the footprint pass: the render pass alone is within 1.25×"
                elif ratio > 1.25:
                    answer = "only with samples cheaper than DVR's"
                else:
                    answer = "missed: the footprint pass and the per-sample rules"
                w(f"| {scene} | {mode} | {fmt(ratio, 2)}× | {fmt(fp, 2)} | {fmt(t, 2)}× | "
                  f"{fmt(rest, 2)}× | {answer} |")
        w("")

    profiles = sorted(glob.glob(os.path.join(args.results, "profile-*.txt")))
    if profiles:
        w("## Where the fast backend's time goes")
        w("")
        w("`perf record` flat profiles (self time, top symbols; no frame pointers, so callers of "
          "library functions such as `memset` are not attributed) of about a second of 512² "
          "frames on one thread, after one set-up frame (renderer set-up and volume loading are "
          "in the profile: `do_lookup_x`, `inflate`, `makeFieldData`, `StepCache::owners` and "
          "`_dl_*` are start-up; `pvm_irq_enable` is the hypervisor's share):")
        w("")
    groups = PROFILE_GROUPS
    breakdown = {}
    for path in profiles:
        name = os.path.basename(path)[len("profile-"):-4]
        full = path[:-4] + ".all"
        if not os.path.exists(full):
            continue
        sums = {g: 0.0 for g, _ in groups}
        sums["other"] = 0.0
        for line in open(full):
            m = re.match(r"\s*([0-9.]+)%\s+(.*)", line)
            if not m:
                continue
            share, symbol = float(m.group(1)), m.group(2)
            group = profile_part(symbol)
            sums[group] += share
        breakdown[name] = sums
    if breakdown:
        names = list(breakdown)
        w("Summed over every symbol of each profile, by the part of the renderer it belongs to "
          "(% of the profile's samples; the kernel's gradient lambda counts as kernel, `over`, "
          "`log` (the chunk size) and the inlined tile body as phases A and C; the footprint "
          "pass's own walks are under the lattice walk, whose functions both passes share; "
          "building the hulls and caches of the first frame is set-up; a loop body inlined "
          "into TBB's `start_for` counts where the function whose loop it is counts, so "
          "\"TBB scheduling\" is TBB's own scheduler):")
        w("")
        def profile_label(name):
            scene = next((s for s in REAL if name.startswith(s + "-")), None)
            return f"{scene} {name[len(scene) + 1:]}" if scene else name

        w("| part | " + " | ".join(profile_label(n) for n in names) + " |")
        w("|---|" + "---:|" * len(names))
        for g in [g for g, _ in groups] + ["other"]:
            w(f"| {g} | " + " | ".join(f"{breakdown[n][g]:.1f}%" for n in names) + " |")
        w("")
        # If everything but the kernel cost nothing, a frame would take the kernel's share of its
        # time: the ratios that frame would reach say whether the kernel alone forbids a target.
        rows = []
        for n in names:
            scene = next((sc for sc in REAL if n.startswith(sc + "-")), None)
            share = breakdown[n]["SIMD kernel (phase B)"] / 100.0
            if not scene or share <= 0:
                continue
            mode = n[len(scene) + 1:]
            ref = ref_ratio.get((scene, mode), (None, None, None))[2]
            peer = vtk_ratio.get(scene, (None, None, None))[2] if mode == "dvr" else None
            rows.append((profile_label(n), share, ref, peer))
        if rows:
            w("Against the targets: were the walk, phases A and C and everything else free, a "
              "frame would take only the kernel's share of its time. The ratios such a frame "
              "would reach (measured ratio / kernel share; the shares are from these 1-thread "
              "profiles, the ratios from the 2-thread runs above):")
            w("")
            w("| profile | kernel share | vs reference, measured | vs reference, kernel only "
              "(target 50×) | vs VTK, measured | vs VTK, kernel only (target 4×) |")
            w("|---|---:|---:|---:|---:|---:|")
            for label, share, ref, peer in rows:
                w(f"| {label} | {100 * share:.0f}% | " + (f"{fmt(ref)}×" if ref else "n/a") + " | "
                  + (f"{fmt(ref / share)}×" if ref else "n/a") + " | "
                  + (f"{fmt(peer, 2)}× | {fmt(peer / share, 2)}×" if peer else "– | –") + " |")
            w("")
    for path in profiles:
        name = os.path.basename(path)[len("profile-"):-4]
        scene = next((s for s in REAL if name.startswith(s + "-")), None)
        label = f"{scene}, {name[len(scene) + 1:]}" if scene else name
        w(f"{label}:")
        w("")
        w("```")
        w(open(path).read().rstrip())
        w("```")
        w("")
    if profiles:
        w("Reading: the SIMD kernel (`ClassifyBatchImpl`, and its gradient lambda) and the "
          "per-sample work of phases A and C in `renderPixel` (positions into slot lanes, the "
          "double-precision front-to-back chain, the termination test per sample, the "
          "screen-door decision `drawn`) take most of a DVR frame; the exact walk "
          "(`LatticeWalker::*`: block exits in k (`cellChange`), finding a cell's block "
          "(`locateBlock`), and mixed cells, whose lattice points' voxels are found 8 at a time "
          "(`NearestVoxelsInCellImpl`)) is most of the footprint pass and of frames that cross "
          "much empty space. Skipped lattice points cost per block, not per point.")
        w("")

    # ---- plots --------------------------------------------------------------------------------
    plots = []
    sizes = [64, 128, 256, 512]
    rows = []
    for n in sizes:
        vals = [fast(r, f"spheres-{n}", m) for m in ("dvr", "aimc-object", "vpimc")]
        if any(v is not None for v in vals):
            rows.append(f"{n} " + " ".join("NaN" if v is None else f"{v:.3f}" for v in vals))
    if rows and gnuplot(
            "set title 'Fast backend: time vs volume size (spheres phantom, 512^2, 2 threads)'\n"
            "set xlabel 'volume side n (n^3 voxels)'\nset ylabel 'ms per frame'\n"
            "set logscale x 2\nset logscale y\n"
            "plot 'd' u 1:2 w lp t 'dvr', '' u 1:3 w lp t 'aimc-object', '' u 1:4 w lp t 'vpimc'\n",
            {"d": "\n".join(rows) + "\n"}, os.path.join(images, "perf-volume-size.png")):
        plots.append(("perf-volume-size.png", "Time vs volume size"))
    rows = []
    for size in (256, 512, 1024):
        vals = []
        for scene in REAL:
            for mode in ("dvr", SCENE_MODE[scene]):
                for t in (1, 2):
                    vals.append(fast(r, scene, mode, size=size, threads=t))
        rows.append(f"{size} " + " ".join("NaN" if v is None else f"{v:.3f}" for v in vals))
    cols = []
    i = 2
    for scene in REAL:
        for mode in ("dvr", SCENE_MODE[scene]):
            for t in (1, 2):
                cols.append(f"'d' u 1:{i} w lp t '{scene} {mode} {t}t'")
                i += 1
    if gnuplot("set title 'Fast backend: time vs image size'\nset xlabel 'image side (pixels)'\n"
               "set ylabel 'ms per frame'\nset logscale x 2\nset logscale y\nset key outside\n"
               "plot " + ", ".join(cols) + "\n",
               {"d": "\n".join(rows) + "\n"}, os.path.join(images, "perf-image-size.png")):
        plots.append(("perf-image-size.png", "Time vs image size"))
    rows = []
    for k, (scene, mode) in enumerate((s, m) for s in REAL for m in MODES):
        t1, t2, _ = thread_ratio[(scene, mode)]
        rows.append(f"{k} \"{scene}\\n{mode}\" {t1 if t1 else 'NaN'} {t2 if t2 else 'NaN'}")
    if gnuplot("set title 'Fast backend: 1 vs 2 threads (512^2)'\nset ylabel 'ms per frame'\n"
               "set style data histograms\nset style histogram clustered gap 1\n"
               "set style fill solid 0.8\nset xtics rotate by -45 font ',8'\nset key top right\n"
               "plot 'd' u 3:xtic(2) t '1 thread', '' u 4 t '2 threads'\n",
               {"d": "\n".join(rows) + "\n"}, os.path.join(images, "perf-threads.png")):
        plots.append(("perf-threads.png", "Time vs thread count"))
    if plots:
        w("## Plots")
        w("")
        for png, title in plots:
            w(f"![{title}](images/{png})")
            w("")

    w("## Re-running")
    w("")
    w("```sh\nsudo apt-get install -y python3-vtk9 xvfb gnuplot-nox   # peer and plots\n"
      "scripts/bench-report.sh                  # build, run everything, rewrite this page and the README summary\n"
      "BENCH_REPS=5 BENCH_LARGE=0 scripts/bench-report.sh   # more repetitions, no 512^3 phantom\n"
      "build-bench/bench/idvr_bench --benchmark_filter='scene:engine/backend:fast/mode:dvr/' "
      "--benchmark_repetitions=5 --benchmark_report_aggregates_only=true\n```")
    w("")
    w("Benchmark names are `render/scene:S/backend:B/mode:M/scheme:X/size:PX/view:AZ/threads:T/"
      "opt:O`, `threads/scene:S/backend:fast/mode:M/scheme:scene/size:512/view:scene` (the "
      "1-thread frames pinned to each CPU and the 2-thread frames, in rounds) and `roofline/volume:N`, so any subset can be selected by regular expression. "
      "Scenes `engine` and `ct-head` need the data folder (`IDVR_DATA`, default "
      "`../shared/data`); without it those runs report an error and the rest still run.")
    w("")
    out = os.path.join(args.docs, "performance.md")
    open(out + ".part", "w").write("\n".join(L))
    os.replace(out + ".part", out)
    print(f"wrote {out}")

    if args.readme:
        def states(oks):
            return ["met" if ok else "missed" for ok in oks]
        targets = [
            ("≥ 50× the reference", list(ref_state.values())),
            ("importance modes ≤ 1.25× DVR",
             [v for (sc, _m), v in mode_state.items() if sc in REAL]),
            ("≥ 4× VTK", list(vtk_state.values())),
            ("dense case ≥ 50% of the roofline", list(dense_state.values())),
            ("peak memory", states(m[0] <= m[2] for m in memory.values())),
            ("1 → 2 threads ≥ 1.8×", list(thread_state.values())),
            ("time linear in samples", states(f[2] >= 0.98 for f in fits)),
            ("ct-head turntable ≥ 10 frames/s (the aim)", states(f >= 10.0 for f in fps_values)),
        ]
        summary = [
            "<!-- performance summary: bench/report.py --readme writes this block from the run "
            "docs/performance.md shows; change the generator, not the block -->",
            f"From the report run of {stamp:%H:%M} UTC, {stamp:%B} {stamp.day}, {stamp.year} "
            f"(512², medians; every ratio is within that one run; every figure, the machine, the "
            f"plots and a profile are in [docs/performance.md](docs/performance.md)):",
            ""]
        times = []
        for scene in REAL:
            ref, _, _ = ref_ratio.get((scene, "dvr"), (None, None, None))
            peer = vtk_ratio.get(scene, (None, None, None))[0]
            times.append(f"`{scene}` {fmt(fast(r, scene, 'dvr'), 0)} ms per frame (the reference "
                         f"{fmt(ref, 0)} ms" + (f", VTK's fixed-point ray caster {fmt(peer, 0)} ms"
                                               if peer else "") + ")")
        summary.append("* Fast plain DVR on 2 threads: " + "; ".join(times) + ". The ratios below "
                       "take the fast frames of the run interleaved with each peer's, so they need "
                       "not equal these figures' quotients.")
        summary += headline
        def named(name, cases):
            counts = target_counts(cases)
            if not counts:
                return name
            return f"{name[:-1]}; {counts})" if name.endswith(")") else f"{name} ({counts})"
        met = [name for name, cases in targets if target_state(cases) == "met"]
        missed = [named(name, cases) for name, cases in targets
                  if target_state(cases) == "missed"]
        undecided = [named(name, cases) for name, cases in targets
                     if target_state(cases) == "undecided"]
        summary.append("* Met: " + ("; ".join(met) or "none") + ". **Missed:** "
                       + ("; ".join(missed) or "none") + "."
                       + (" Undecided (the run's own noise straddles the threshold): "
                          + "; ".join(undecided) + "." if undecided else ""))
        profile = breakdown.get("ct-head-dvr") if breakdown else None
        if profile:
            share = profile["SIMD kernel (phase B)"] / 100.0
            ref = ref_ratio.get(("ct-head", "dvr"), (None, None, None))[2]
            peer = vtk_ratio.get("ct-head", (None, None, None))[2]
            reach = ", ".join(x for x in (
                f"{fmt(ref / share)}× the reference" if ref and share > 0 else None,
                f"{fmt(peer / share, 2)}× VTK" if peer and share > 0 else None) if x)
            summary.append(
                f"* Where a ct-head DVR frame's time goes (1-thread perf profile, summed by part): "
                f"the SIMD kernel {profile['SIMD kernel (phase B)']:.0f}%, the lattice walk "
                f"{profile['lattice walk']:.0f}%, phases A and C "
                f"{profile['phases A and C (events, lanes, compositing)']:.0f}%"
                + (f"; a frame that paid for its kernel alone would reach {reach}" if reach else "")
                + ".")
        dvr_rows = [row for row in kernel_rows if row["mode"] == "dvr"]
        if dvr_rows:
            def share_text(row):
                e = f" (± {100 * row['error']:.0f} points)" if row["error"] is not None else ""
                return f"{100 * row['share']:.0f}%{e} of {row['scene']}'s DVR frame"
            summary.append(
                "* The SIMD kernel alone (frames with each kernel call made twice) takes "
                + ", ".join(share_text(row) for row in dvr_rows)
                + "; beyond two standard errors, it alone takes more than a target leaves for the "
                "whole frame " + ("for " + "; ".join(kernel_over) if kernel_over else "in no case")
                + " (docs/performance.md, \"The kernel's own cost\").")
        summary.append("<!-- end of performance summary -->")
        try:
            text = open(args.readme).read()
        except OSError as e:
            sys.exit(f"{args.readme}: cannot read the README ({e.strerror})")
        begin = text.find("<!-- performance summary:")
        end = text.find("<!-- end of performance summary -->")
        if begin < 0 or end < begin:
            sys.exit(f"{args.readme}: no performance summary block (from '<!-- performance "
                     f"summary:' to '<!-- end of performance summary -->') to rewrite")
        end += len("<!-- end of performance summary -->")
        open(args.readme + ".part", "w").write(text[:begin] + "\n".join(summary) + text[end:])
        os.replace(args.readme + ".part", args.readme)
        print(f"wrote {args.readme}")


if __name__ == "__main__":
    main()
