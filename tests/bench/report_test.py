"""Tests of bench/report.py's verdicts: the 95% intervals of the target ratios and how a case
and a target are judged with them. Run by CTest (label bench) as
python3 -m unittest tests/bench/report_test.py, from the source folder."""
import json
import os
import subprocess
import sys
import tempfile
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
sys.path.insert(0, os.path.join(ROOT, "bench"))
import report  # noqa: E402


def entry(name, real_ms, run_type="iteration", aggregate=None, reps=None):
    b = {"name": name, "run_name": name, "run_type": run_type, "real_time": real_ms,
         "cpu_time": 2 * real_ms, "time_unit": "ms", "samples": 1e6}
    if aggregate:
        b["aggregate_name"] = aggregate
        b["repetitions"] = reps
    return b


def verdict_cell(row):
    """The target column of a row of the threads table."""
    return [c.strip() for c in row.strip("|").split("|")][6]


def fast_name(mode, threads):
    return (f"render/scene:engine/backend:fast/mode:{mode}/scheme:scene/size:512/view:scene/"
            f"threads:{threads}/opt:default/process_time/real_time")


class RatioInterval(unittest.TestCase):
    def test_constant_repetitions_give_the_exact_ratio(self):
        self.assertEqual(report.ratio_interval([10.0] * 5, [4.0] * 5, "k"), (2.5, 2.5))

    def test_same_key_same_interval_and_the_median_ratio_inside(self):
        num = [180, 200, 190, 230, 185, 210, 195]
        den = [100, 104, 98, 120, 101, 99, 103]
        a = report.ratio_interval(num, den, "case")
        self.assertEqual(a, report.ratio_interval(num, den, "case"))
        point = 195 / 101
        self.assertLess(a[0], point)
        self.assertGreater(a[1], point)

    def test_more_spread_gives_a_wider_interval(self):
        den = [100.0, 101, 99, 100, 102, 98, 100]
        tight = report.ratio_interval([200.0, 201, 199, 200, 202, 198, 200], den, "k")
        loose = report.ratio_interval([150.0, 250, 180, 200, 230, 170, 210], den, "k")
        self.assertLess(tight[1] - tight[0], loose[1] - loose[0])

    def test_sides_are_resampled_independently(self):
        # Paired resampling (one index for both sides) would keep every ratio at 2 here.
        num = [100.0, 200, 300, 400, 500]
        den = [50.0, 100, 150, 200, 250]
        lo, hi = report.ratio_interval(num, den, "k")
        self.assertLess(lo, 1.5)
        self.assertGreater(hi, 3.0)

    def test_median_and_standard_error_give_a_log_normal_interval(self):
        lo, hi = report.ratio_interval((200.0, 10.0), (100.0, 5.0), "k")
        half = 1.96 * (0.05 ** 2 + 0.05 ** 2) ** 0.5
        self.assertAlmostEqual(lo, 2.0 * 2.718281828459045 ** -half, places=9)
        self.assertAlmostEqual(hi, 2.0 * 2.718281828459045 ** half, places=9)

    def test_no_spread_no_interval(self):
        self.assertIsNone(report.ratio_interval(None, [1.0, 2.0], "k"))
        self.assertIsNone(report.spread({"time_ms": 5.0, "error": None, "reps": 1}))


class Judge(unittest.TestCase):
    at_least = staticmethod(lambda x: x >= 1.8)
    at_most = staticmethod(lambda x: x <= 1.25)

    def test_cases(self):
        self.assertEqual(report.judge(1.9, (1.85, 2.0), self.at_least), "met")
        self.assertEqual(report.judge(1.7, (1.6, 1.79), self.at_least), "missed")
        self.assertEqual(report.judge(1.85, (1.7, 1.95), self.at_least), "undecided")
        self.assertEqual(report.judge(1.75, (1.7, 1.95), self.at_least), "undecided")
        self.assertEqual(report.judge(1.1, (1.0, 1.2), self.at_most), "met")
        self.assertEqual(report.judge(1.3, (1.26, 1.4), self.at_most), "missed")
        self.assertEqual(report.judge(1.2, (1.1, 1.3), self.at_most), "undecided")

    def test_without_an_interval_the_median_decides(self):
        self.assertEqual(report.judge(1.9, None, self.at_least), "met")
        self.assertEqual(report.judge(1.7, None, self.at_least), "missed")
        self.assertIsNone(report.judge(None, (1.0, 2.0), self.at_least))

    def test_targets(self):
        self.assertEqual(report.target_state(["met", "met"]), "met")
        self.assertEqual(report.target_state(["met", "undecided", "missed"]), "missed")
        self.assertEqual(report.target_state(["met", "undecided", None]), "undecided")
        self.assertIsNone(report.target_state([None]))
        self.assertEqual(report.target_counts(["met", "missed", "missed"]),
                         "3 cases: 1 met, 2 missed")


class LoadRuns(unittest.TestCase):
    def test_repetitions_beside_aggregates_are_kept(self):
        with tempfile.TemporaryDirectory() as d:
            name = fast_name("dvr", 2)
            doc = {"benchmarks": [entry(name, t) for t in (10.0, 12.0, 11.0)] + [
                entry(name, 11.0, "aggregate", "median", 3),
                entry(name, 1.0, "aggregate", "stddev", 3)]}
            json.dump(doc, open(os.path.join(d, "fast-core.json"), "w"))
            run = report.Results(d).find(["fast-core"], mode="dvr", threads=2)
            self.assertEqual(run["time_ms"], 11.0)
            self.assertEqual(run["frames"], [10.0, 12.0, 11.0])
            self.assertEqual(report.spread(run), [10.0, 12.0, 11.0])

    def test_aggregates_only_give_the_median_and_its_error(self):
        with tempfile.TemporaryDirectory() as d:
            name = fast_name("dvr", 2)
            doc = {"benchmarks": [entry(name, 11.0, "aggregate", "median", 4),
                                  entry(name, 2.0, "aggregate", "stddev", 4)]}
            json.dump(doc, open(os.path.join(d, "fast-core.json"), "w"))
            run = report.Results(d).find(["fast-core"], mode="dvr", threads=2)
            self.assertNotIn("frames", run)
            median, se = report.spread(run)
            self.assertEqual(median, 11.0)
            self.assertAlmostEqual(se, 1.2533 * 2.0 / 2.0)


class OtherProcesses(unittest.TestCase):
    """Whether a run shared the machine: the CPU time /proc/stat counts beyond the run's own."""

    START = "cpu  1000 0 200 5000 10 0 5 0 0 0\n"
    CHILDREN_START = "0m0.010s 0m0.002s\n0m30.000s 0m2.000s\n"

    def test_bash_times_gives_the_childrens_user_and_system_seconds(self):
        self.assertAlmostEqual(report.bash_times_children(self.CHILDREN_START), 32.0)
        self.assertAlmostEqual(report.bash_times_children("0m0s 0m0s\n1m2.5s 0m0.25s\n"), 62.75)
        self.assertIsNone(report.bash_times_children("0m0.010s 0m0.002s\n"))
        self.assertIsNone(report.bash_times_children("0m0.010s 0m0.002s\n1h 2m\n"))

    def test_busy_time_beyond_the_runs_own_is_the_others(self):
        # 600 s of wall time on 2 CPUs at 100 ticks/s: 120000 ticks, 90000 of them busy
        # (user, nice, system, irq, softirq), 1000 stolen; the run's children took 840 s.
        end = "cpu  80000 1000 9200 33000 1010 500 505 1000 0 0\n"
        children_end = "0m0.020s 0m0.004s\n13m30.000s 1m2.000s\n"
        o = report.other_processes(self.START, end, self.CHILDREN_START, children_end, "100", 2)
        self.assertAlmostEqual(o["wall_s"], 600.0)
        self.assertAlmostEqual(o["busy_s"], 900.0)
        self.assertAlmostEqual(o["ours_s"], 840.0)
        self.assertAlmostEqual(o["others_s"], 60.0)
        self.assertAlmostEqual(o["others_cpus"], 0.1)
        self.assertAlmostEqual(o["steal_s"], 10.0)

    def test_missing_or_malformed_files_give_nothing(self):
        end = "cpu  80000 1000 9200 33000 1010 500 505 1000 0 0\n"
        self.assertIsNone(report.other_processes("", end, self.CHILDREN_START,
                                                 self.CHILDREN_START, "100", 2))
        self.assertIsNone(report.other_processes(self.START, end, self.CHILDREN_START, "",
                                                 "100", 2))
        self.assertIsNone(report.other_processes(self.START, end, self.CHILDREN_START,
                                                 self.CHILDREN_START, "x", 2))


class ProfileParts(unittest.TestCase):
    """Where a profile's symbol (as scripts/bench-report.sh names it) is counted."""

    def test_tbb_loop_bodies_count_with_the_function_whose_loop_they_are(self):
        # Until December 18 the set-up loops of StepCache, their names cut to 140 characters
        # before they were classified, counted as TBB scheduling.
        self.assertEqual(report.profile_part("TBB body of idvr::fast::StepCache::owners (inlined)"),
                         "set-up and loading (first frame, volume)")
        self.assertEqual(report.profile_part("TBB body of regionVoxels (inlined)"),
                         "set-up and loading (first frame, volume)")
        self.assertEqual(report.profile_part("TBB body of FastRenderer::render"),
                         "phases A and C (events, lanes, compositing)")
        self.assertEqual(
            report.profile_part("TBB body of FootprintTracer::tracePass (footprint rays, inlined)"),
            "footprint pass and 2D maps")

    def test_the_scheduler_itself_is_tbb_scheduling(self):
        self.assertEqual(report.profile_part("[.] tbb::detail::r1::task_dispatcher::receive_or_steal_task"),
                         "TBB scheduling")
        self.assertEqual(report.profile_part("TBB body (a name perf could not demangle)"),
                         "TBB scheduling")

    def test_phase_a_sample_tests_are_phase_a(self):
        self.assertEqual(report.profile_part("[.] idvr::fast::N_AVX3::LiveSamplesImpl"),
                         "phases A and C (events, lanes, compositing)")


class WholeReport(unittest.TestCase):
    """The thread target of a synthetic run, end to end: the verdict in the table and the
    README block follows the interval, not the median alone."""

    def render(self, one_thread, two_threads, files=None):
        d = tempfile.mkdtemp()
        open(os.path.join(d, "lscpu.txt"), "w").write("Model name: test\nCPU(s): 2\n")
        for name, text in (files or {}).items():
            open(os.path.join(d, name), "w").write(text)
        frames = []
        for mode in ("dvr", "mimp-cylindrical"):
            for threads, times in ((1, one_thread), (2, two_threads)):
                frames += [entry(fast_name(mode, threads), t) for t in times]
        json.dump({"benchmarks": frames}, open(os.path.join(d, "fast-core.json"), "w"))
        docs = os.path.join(d, "docs")
        os.makedirs(docs)
        readme = os.path.join(d, "README.md")
        open(readme, "w").write("x\n<!-- performance summary: -->\nold\n"
                                "<!-- end of performance summary -->\ny\n")
        subprocess.run([sys.executable, os.path.join(ROOT, "bench", "report.py"), "--results", d,
                        "--docs", docs, "--readme", readme], check=True, capture_output=True)
        page = open(os.path.join(docs, "performance.md")).read()
        section = page.split("## Threads", 1)[1].split("\n## ", 1)[0]
        thread_row = [line for line in section.splitlines() if line.startswith("| engine | dvr |")]
        return page, thread_row, open(readme).read()

    def test_a_speed_up_whose_interval_straddles_the_target_is_undecided(self):
        page, row, readme = self.render([180, 200, 190, 170, 210, 185, 195],
                                        [100, 104, 98, 120, 92, 110, 101])
        self.assertTrue(row and verdict_cell(row[0]) == "undecided", row)
        self.assertIn("1 → 2 threads ≥ 1.8× (2 cases: 2 undecided)", readme)
        self.assertIn("Undecided (the run's own noise straddles the threshold)", readme)

    def test_a_clear_speed_up_is_met_and_a_clear_shortfall_missed(self):
        _, row, readme = self.render([200, 201, 199, 200, 202], [100, 101, 99, 100, 100])
        self.assertTrue(row and verdict_cell(row[0]) == "met", row)
        _, row, readme = self.render([150, 151, 149, 150, 152], [100, 101, 99, 100, 100])
        self.assertTrue(row and verdict_cell(row[0]) == "**missed**", row)
        self.assertIn("**Missed:** 1 → 2 threads ≥ 1.8× (2 cases: 2 missed)", readme)

    def test_a_run_is_labelled_loaded_by_the_cpu_time_other_processes_took(self):
        # The load average at the start (just after the build) says loaded; the CPU time says
        # which it was. 600 s on 2 CPUs: the run took 1000 s, the others 20 or 200.
        def files(others_ticks):
            return {"loadavg-start": "1.9 1.2 0.8 1/100 1\n",
                    "cpustat-start": "cpu  0 0 0 0 0 0 0 0 0 0\n",
                    "cpustat-end": f"cpu  {100000 + others_ticks} 0 0 {20000 - others_ticks} "
                                   f"0 0 0 0 0 0\n",
                    "children-cpu-start": "0m0s 0m0s\n0m0s 0m0s\n",
                    "children-cpu-end": "0m0s 0m0s\n16m40s 0m0s\n",
                    "clk-tck": "100\n", "quiet-wait": "15 3 1000\n"}
        times = ([200, 201, 199], [100, 101, 99])
        page, _, _ = self.render(*times, files=files(2000))
        self.assertNotIn("Measured on a loaded machine", page)
        self.assertIn("* Other processes: 20.0 CPU-seconds during the 10.0-minute run (0.033 of "
                      "a CPU on average; the run's own processes took 1000 CPU-seconds", page)
        self.assertIn("after 15 s of waiting", page)
        page, _, _ = self.render(*times, files=files(20000))
        self.assertIn("> **Measured on a loaded machine.** Other jobs (compilers, test suites) "
                      "shared the two cores during this run: other processes took 200 "
                      "CPU-seconds during the 10-minute run, 0.33 of a CPU on average.", page)
        without = {k: v for k, v in files(0).items() if k == "loadavg-start"}
        page, _, _ = self.render(*times, files=without)
        self.assertIn("Measured on a loaded machine", page)  # the old rule, from the load average

    def test_frames_pinned_at_one_moment_decide_the_thread_target(self):
        # The core runs say 2.0× (their 1-thread frames minutes from the 2-thread ones, on
        # either CPU); the rounds of pinned frames say what the threading gave, and decide.
        def rounds(cpu0, cpu1, two):
            name = ("threads/scene:engine/backend:fast/mode:dvr/scheme:scene/size:512/"
                    "view:scene/iterations:1/manual_time")
            runs = []
            for a, b, t in zip(cpu0, cpu1, two):
                fast, slow = min(a, b), max(a, b)
                runs.append(dict(entry(name, 3 * (a + b + t)), ms_1_thread_cpu0=a,
                                 ms_1_thread_cpu1=b, ms_2_threads=t, speed_up=fast / t,
                                 allowed=1 + fast / slow, capacity=1 / (1 / a + 1 / b) / t,
                                 rounds=3))
            return {"thread-rounds.json": json.dumps({"benchmarks": runs})}
        times = ([200, 201, 199, 200, 202], [100, 101, 99, 100, 100])
        # CPU 0 half again as slow as CPU 1: at most 1.67× against CPU 1; 2-thread frames at
        # 125 ms get 96% of the 120 ms the two allow.
        page, row, readme = self.render(*times, files=rounds(
            [300, 303, 297, 300, 301], [200, 202, 198, 200, 199], [125, 126, 124, 125, 125]))
        cells = [c.strip() for c in row[0].strip("|").split("|")]
        self.assertEqual(cells[2:], ["200", "125", "1.60×", "1.59–1.60×", "**missed**",
                                     "300 / 200", "1.67×", "96%", "2.00×"])
        self.assertIn("* 1 → 2 threads (pinned, at one moment): **1.60–2.00×** (target ≥ 1.8×: "
                      "**missed**, 2 cases: 1 met, 1 missed); the two CPUs' speeds allowed at "
                      "most 1.67× against the faster, and the 2-thread frames got 96% of the two "
                      "CPUs' capacity.", page)
        self.assertIn("medians over 5 repetitions (15 rounds per case)", page)
        _, row, _ = self.render(*times, files=rounds(
            [200, 202, 198, 200, 201], [201, 200, 199, 203, 200], [104, 103, 105, 104, 104]))
        self.assertEqual(verdict_cell(row[0]), "met")
        # Without that run the core runs decide, as before.
        _, row, _ = self.render(*times)
        cells = [c.strip() for c in row[0].strip("|").split("|")]
        self.assertEqual(cells[4], "2.00×")
        self.assertEqual(len(cells), 8)


if __name__ == "__main__":
    unittest.main()
