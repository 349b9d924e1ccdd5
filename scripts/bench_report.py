#!/usr/bin/env python3
"""Renders docs/results.md from the raw outputs scripts/bench.sh keeps in build/bench-results/.

  scripts/bench_report.py RESULTS_DIR OUT.md

RESULTS_DIR holds quality/ (objects_cv.txt, lccp_eval.txt, eval_<pipeline>_<set>.json, machine.txt) and speed/
(<bench>.json in Google Benchmark's format, machine.txt); a missing half is named as missing in the output.
The file opens with the summary tables that README's "Measured results" copies.
"""

import functools
import json
import pathlib
import re
import sys

PIPELINES = [("structure_discovery", "structure discovery"), ("hough_mean_shift", "Hough + mean shift"),
             ("tabletop", "PCL tabletop baseline")]
SETS = [("mosd", "mOSD learn (45 scenes)"), ("synthetic", "synthetic simple (30)"),
        ("synthetic-clutter", "synthetic clutter (30)")]


def pct(x):
    return "-" if x is None else f"{100.0 * x:.1f}"


def ms(x):
    return f"{x:.1f}" if x < 1000 else f"{x:.0f}"


def machine(dir_):
    f = dir_ / "machine.txt"
    if not f.exists():
        return None
    return dict(line.split("=", 1) for line in f.read_text().splitlines() if "=" in line)


def describe(m):
    return f"{m['cpu']}, {m['cores']} cores, load average {m['load']} at the start, commit {m['commit']}"


# objects_cv's FormatPooled line: "<label> scenes N objects N | overlap P/R/F a b c | boundary P/R/F a b c |
# %75 a | found(mask) a | recall@5 objects a | recall@10 ranked a | objects median a ms".
POOLED = re.compile(
    r"^(?P<label>.*?)\s+scenes\s+(?P<scenes>\d+) objects\s+(?P<objects>\d+) \| overlap P/R/F\s+(?P<op>[\d.]+)\s+"
    r"(?P<or>[\d.]+)\s+(?P<of>[\d.]+) \| boundary P/R/F\s+(?P<bp>[\d.]+)\s+(?P<br>[\d.]+)\s+(?P<bf>[\d.]+) \| "
    r"%75\s+(?P<d75>[\d.]+) \| found\(mask\)\s+(?P<found>[\d.]+) \| recall@5 objects\s+(?P<r5>[\d.]+) \| "
    r"recall@10 ranked\s+(?P<r10>[\d.]+)")
# ... "| scene seg found(mask) a" at the end: found in the segmentation's own scene segmentation.
SCENE_FOUND = re.compile(r"\| scene seg found\(mask\)\s+([\d.]+)")


def parse_objects_cv(text):
    rows, chosen = {}, []
    for line in text.splitlines():
        m = POOLED.match(line)
        if m:
            row = m.groupdict()
            scene = SCENE_FOUND.search(line)
            row["sfound"] = scene.group(1) if scene else "–"
            rows[m.group("label").strip()] = row
        elif line.startswith("fold ") or line.startswith("chosen on all scenes"):
            chosen.append(line.strip())
    return rows, chosen


# lccp_eval's summary line: "lccp <set> | scenes N objects N | found mask/box a b | segment precision a | mean best
# IoU a | over/under n n | overlap P/R/F a b c | boundary P/R/F a b c | %75 a | median/p95 ms a b".
LCCP = re.compile(
    r"^lccp (?P<set>.*?) \| scenes (?P<scenes>\d+) objects (?P<objects>\d+) \| found mask/box (?P<fm>[\d.]+) "
    r"(?P<fb>[\d.]+) \|.*\| overlap P/R/F (?P<op>[\d.]+) (?P<or>[\d.]+) (?P<of>[\d.]+) \| boundary P/R/F "
    r"(?P<bp>[\d.]+) (?P<br>[\d.]+) (?P<bf>[\d.]+) \| %75 (?P<d75>[\d.]+) \| median/p95 ms (?P<med>[\d.]+) "
    r"(?P<p95>[\d.]+)")


def parse_lccp_eval(qdir):
    """set name -> the summary line's fields; {} when lccp_eval.txt is missing or unreadable."""
    try:
        text = (qdir / "lccp_eval.txt").read_text()
    except OSError:
        return {}
    return {m.group("set"): m.groupdict() for m in map(LCCP.match, text.splitlines()) if m}


def lccp_details(qdir):
    out = ["### PCL's LCCP baseline", "",
           "Supervoxels + LCCPSegmentation with PCL's RGB-D example parameters (docs/structure-discovery.md), scored "
           "like structure discovery's scene segmentation: found = some LCCP segment with mask IoU >= 0.5 (box: "
           "PASCAL). The unseen-object metrics score LCCP's object-sized segments (500-60000 pixels, box at most half "
           "the image's width and height: the baseline's rule, not PCL's). Time = supervoxels + LCCP per frame.", "",
           "```", "DISCERN_DATA_DIR=../shared/data build/tests/bench/lccp_eval --simple=30 --clutter=30", "```", ""]
    rows = parse_lccp_eval(qdir)
    if not rows:
        return out + ["(not run: lccp_eval.txt missing)", ""]
    out += ["| set | scenes | objects | found mask / box | overlap P / R / F | boundary P / R / F | %75 | median / p95 ms |",
            "|---|---|---|---|---|---|---|---|"]
    for name, r in rows.items():
        out.append(f"| {name} | {r['scenes']} | {r['objects']} | {r['fm']} / {r['fb']} | {r['op']} / {r['or']} / "
                   f"{r['of']} | {r['bp']} / {r['br']} / {r['bf']} | {r['d75']} | {r['med']} / {r['p95']} |")
    return out + [""]


@functools.lru_cache(maxsize=None)
def load_eval(qdir, pipeline, set_):
    f = qdir / f"eval_{pipeline}_{set_}.json"
    try:
        return json.loads(f.read_text())
    except (OSError, ValueError) as e:
        print(f"bench_report: {f} unreadable ({e}); its rows say missing", file=sys.stderr)
        return None


def bench_medians(sdir, name):
    """run_name -> the median aggregate's entry of one Google Benchmark JSON output."""
    f = sdir / f"{name}.json"
    if not f.exists():
        return {}
    out = {}
    for b in json.loads(f.read_text()).get("benchmarks", []):
        if b.get("aggregate_name") == "median":
            # "BM_Fh10_PairedWithOpenCv/1/iterations:10/real_time" -> "BM_Fh10_PairedWithOpenCv/1"
            parts = [p for p in b["run_name"].split("/")
                     if p not in ("real_time", "process_time") and not p.startswith("iterations:")]
            out["/".join(parts)] = b
    return out


def quality_summary(qdir):
    cv_rows, _ = parse_objects_cv((qdir / "objects_cv.txt").read_text())
    held = cv_rows.get("held-out (the result)")
    lines = ["| pipeline | mOSD learn: found (mask / box), recall@10 | object segmentation, overlap F / boundary F / "
             "%75: mOSD learn | synthetic simple | synthetic clutter |", "|---|---|---|---|---|"]
    for key, name in PIPELINES:
        ev = {s: load_eval(qdir, key, s) for s, _ in SETS}
        learn = ev["mosd"]["overall"] if ev["mosd"] else None
        found = "-" if not learn else (f"{pct(learn['found_mask_rate'])} / {pct(learn['found_box_rate'])} %, "
                                       f"{pct(learn['recall_at_k_mask'].get('10'))} %")

        def uois(o):
            return "-" if not o else (f"{pct(o['overall']['uois_overlap_f'])} / {pct(o['overall']['uois_boundary_f'])}"
                                      f" / {pct(o['overall']['uois_075'])} %")
        if key == "structure_discovery" and held:
            # Its options are chosen on the learn set: the held-out folds' figures (found in the scene
            # segmentation, recall@10 of the ranked list); the box criterion only in-sample, through the service.
            box = "-" if not learn else pct(learn["found_box_rate"])
            found = f"{held['sfound']} % (box {box} % in-sample), {held['r10']} % (held-out folds)"
            learn_seg = f"{held['of']} / {held['bf']} / {held['d75']} % (held-out folds)"
        else:
            learn_seg = uois(ev["mosd"]) + " (in-sample)"
        lines.append(f"| {name} | {found} | {learn_seg} | {uois(ev['synthetic'])} | {uois(ev['synthetic-clutter'])} |")
    return lines


def speed_summary(sdir):
    st = bench_medians(sdir, "structure_bench")
    ob = bench_medians(sdir, "objects_bench")
    pl = bench_medians(sdir, "planes_bench")
    rc = bench_medians(sdir, "recognition_bench")

    def t(d, k, field="real_time"):
        return d[k][field] if k in d else None

    def pair(a, b, unit=" ms", prefix=""):
        if a is None or b is None:
            return "-"
        return f"{prefix}{ms(a)} / {prefix}{ms(b)}{unit}"

    def cell(d, a, b, field="real_time", prefix=""):
        return pair(t(d, a, field), t(d, b, field), prefix=prefix)

    lines = ["| stage | wall, median | CPU, median | command |", "|---|---|---|---|"]
    lines.append("| structure discovery, mOSD / synthetic frame, 2 threads (CPU: at 1 thread, the calling thread's) | "
                 f"{cell(st, 'BM_Structure_Mosd/2', 'BM_Structure_Synthetic/2')} | "
                 f"{cell(st, 'BM_Structure_Mosd/1', 'BM_Structure_Synthetic/1', 'cpu_time')} | "
                 "`structure_bench --benchmark_filter=BM_Structure_` |")
    def cell3(d, names, field="real_time", prefix="+"):
        values = [t(d, n, field) for n in names]
        if any(v is None for v in values):
            return "-"
        return " / ".join(f"{prefix}{ms(v)}" for v in values) + " ms"

    objects = ["BM_Objects_Mosd/split:1", "BM_Objects_Synthetic/split:1", "BM_Objects_Clutter/split:1"]
    lines.append("| roles and object segmentation on top, mOSD / synthetic / synthetic clutter (CPU: the calling "
                 f"thread's) | {cell3(ob, objects)} | {cell3(ob, objects, 'cpu_time')} | "
                 "`objects_bench --benchmark_filter=BM_Objects_` |")
    p1, p2 = st.get("BM_Fh10_PairedWithOpenCv/1"), st.get("BM_Fh10_PairedWithOpenCv/2")
    if p1 and p2:
        lines.append("| FH, ten image thresholds, ours against OpenCV ximgproc at 1 / 2 threads | "
                     f"{ms(p1['ours_wall_ms'])} / {ms(p2['ours_wall_ms'])} ms against {ms(p1['opencv_wall_ms'])} / "
                     f"{ms(p2['opencv_wall_ms'])} ms: {p1['ratio_wall']:.1f}x / {p2['ratio_wall']:.1f}x | "
                     f"{p1['ratio_cpu']:.1f}x / {p2['ratio_cpu']:.1f}x | "
                     "`structure_bench --benchmark_filter=Fh10_Paired` |")
    lc = bench_medians(sdir, "lccp_bench")
    if "BM_Lccp_Mosd" in lc or "BM_Lccp_Synthetic" in lc:
        lines.append("| PCL's LCCP, mOSD / synthetic frame, 1 thread (CPU: the process's) | "
                     f"{cell(lc, 'BM_Lccp_Mosd', 'BM_Lccp_Synthetic')} | "
                     f"{cell(lc, 'BM_Lccp_Mosd', 'BM_Lccp_Synthetic', 'median_cpu_ms')} | `lccp_bench` |")
    lines.append("| Hough + mean shift / PCL tabletop, mOSD learn0 frame (CPU: the process's) | "
                 f"{cell(pl, 'BM_HoughMeanShift/1', 'BM_Tabletop/1')} | "
                 f"{cell(pl, 'BM_HoughMeanShift/1', 'BM_Tabletop/1', 'cpu_time')} | `planes_bench` |")
    r1, r0 = "BM_Recognize/models:10/mode:0/regions:1/pose:1", "BM_Recognize/models:10/mode:0/regions:0/pose:1"
    lines.append("| recognition, 10 models, six candidate regions / whole frame (CPU: the process's) | "
                 f"{cell(rc, r1, r0)} | {cell(rc, r1, r0, 'process_cpu_ms')} | "
                 "`recognition_bench --benchmark_filter=BM_Recognize` |")
    return lines


def quality_details(qdir):
    out = []
    cv_rows, chosen = parse_objects_cv((qdir / "objects_cv.txt").read_text())
    out += ["### Structure discovery's object segmentation, mOSD learn set, held-out folds", "",
            "5-fold cross-validation, folds stratified by category; each fold's options are chosen on the other four "
            "and scored on it (docs/objects.md); where configurations tie on the learn folds, 60 synthetic clutter "
            "scenes of other seeds (1001-1060) decide. The synthetic rows use the options chosen on all 45 scenes "
            "(the defaults) and are never tuned on.", "",
            "```", "DISCERN_DATA_DIR=../shared/data build/tests/core/objects/objects_cv --simple=30 --clutter=30", "```",
            "",
            "| set | scenes | objects | overlap P / R / F | boundary P / R / F | %75 | found (mask) | recall@5 objects |"
            " recall@10 ranked | scene seg. found (mask) |", "|---|---|---|---|---|---|---|---|---|---|"]
    for label, name in [("held-out (the result)", "**learn, held-out folds**")] + \
            [(k, "learn, held-out, " + k.split("held-out ", 1)[1]) for k in cv_rows
             if k.startswith("held-out ") and k != "held-out (the result)"] + \
            [("synthetic simple, chosen", "synthetic simple"), ("synthetic clutter, chosen", "synthetic clutter"),
             ("chosen, in-sample", "learn, in-sample (not a result)")]:
        r = cv_rows.get(label)
        if r:
            out.append(f"| {name} | {r['scenes']} | {r['objects']} | {r['op']} / {r['or']} / {r['of']} | "
                       f"{r['bp']} / {r['br']} / {r['bf']} | {r['d75']} | {r['found']} | {r['r5']} | {r['r10']} | "
                       f"{r['sfound']} |")
    out += [""] + [f"- {c}" for c in chosen] + [""]

    out += ["### Every pipeline through the service", "",
            "`discern-client eval` against a `discern-server` that bench.sh starts on the same machine (defaults, "
            "a fresh model store). Found = the scene segmentation's best segment has mask IoU >= 0.5 (box: PASCAL "
            "IoU >= 0.5); recall@K over the ranked list's own masks; the unseen-object metrics (docs/metrics.md) "
            "score the object segmentation; time = the client's round trip per frame.", "",
            "```", "build/bin/discern-server --port 50778 --model_store /tmp/m.db &",
            "for p in structure_discovery hough_mean_shift tabletop; do",
            "  for d in ../shared/data/mosd/learn synthetic:30 synthetic-clutter:30; do",
            "    build/bin/discern-client --server 127.0.0.1:50778 --pipeline $p eval $d --json; done; done", "```", "",
            "| pipeline | set | objects | found mask / box | any ranked, mask | recall@1 / 5 / 10 | overlap P / R / F |"
            " boundary P / R / F | %75 | median / p95 ms |", "|---|---|---|---|---|---|---|---|---|---|"]
    for key, name in PIPELINES:
        for s, sname in SETS:
            ev = load_eval(qdir, key, s)
            if not ev:
                out.append(f"| {name} | {sname} | missing | | | | | | | |")
                continue
            o = ev["overall"]
            rk = o["recall_at_k_mask"]
            out.append(
                f"| {name} | {sname} | {o['objects']} | {pct(o['found_mask_rate'])} / {pct(o['found_box_rate'])} | "
                f"{pct(o['found_mask_rate_structures'])} | {pct(rk.get('1'))} / {pct(rk.get('5'))} / "
                f"{pct(rk.get('10'))} | {pct(o['uois_overlap_precision'])} / {pct(o['uois_overlap_recall'])} / "
                f"{pct(o['uois_overlap_f'])} | {pct(o['uois_boundary_precision'])} / {pct(o['uois_boundary_recall'])}"
                f" / {pct(o['uois_boundary_f'])} | {pct(o['uois_075'])} | {o['median_ms']:.0f} / {o['p95_ms']:.0f} |")
    out += ["", "mOSD learn set by category (found mask / box, recall@10; overlap F / boundary F / %75):", "",
            "| category | objects | " + " | ".join(n for _, n in PIPELINES) + " |",
            "|---|---|" + "---|" * len(PIPELINES)]
    evs = [load_eval(qdir, k, "mosd") for k, _ in PIPELINES]
    if evs[0]:
        for i, cat in enumerate(evs[0]["categories"]):
            cells = []
            for ev in evs:
                c = ev["categories"][i] if ev and i < len(ev["categories"]) else None
                cells.append("-" if not c else
                             f"{pct(c['found_mask_rate'])} / {pct(c['found_box_rate'])}, "
                             f"{pct(c['recall_at_k_mask'].get('10'))}; {pct(c['uois_overlap_f'])} / "
                             f"{pct(c['uois_boundary_f'])} / {pct(c['uois_075'])}")
            out.append(f"| {cat['category']} | {cat['objects']} | " + " | ".join(cells) + " |")
    return out + [""] + lccp_details(qdir)


def bench_table(d, title, command, counters=()):
    out = [f"### {title}", "", "```", command, "```", ""]
    if not d:
        return out + ["(not run)", ""]
    if counters == "auto":  # every per-stage median the benchmark reports
        counters = sorted({k for b in d.values() for k in b if k.endswith("_ms")})
    out += ["| benchmark | wall (ms) | CPU (ms) | " + " | ".join(counters) + " |" if counters else
            "| benchmark | wall (ms) | CPU (ms) |",
            "|---|---|---|" + "---|" * len(counters)]
    for name, b in d.items():
        scale = {"ns": 1e-6, "us": 1e-3, "ms": 1.0, "s": 1e3}[b.get("time_unit", "ns")]
        row = f"| {name} | {ms(b['real_time'] * scale)} | {ms(b['cpu_time'] * scale)} |"
        for c in counters:
            row += f" {b[c]:.1f} |" if c in b else " |"
        out.append(row)
    return out + [""]


def speed_details(sdir):
    reps = "--benchmark_repetitions=5 --benchmark_report_aggregates_only=true"
    data = "DISCERN_DATA_DIR=../shared/data"
    out = ["Medians of 5 repetitions (`BENCH_REPETITIONS`); wall = real time per frame or call. CPU is the "
           "calling thread's unless the benchmark measures the whole process (planes_bench; recognition_bench's "
           "`process_cpu_ms`). On a loaded machine wall times stretch far more than CPU times.", ""]
    out += bench_table(bench_medians(sdir, "structure_bench"),
                       "structure_bench: DiscoverStructures and FH against OpenCV",
                       f"{data} build/tests/bench/structure_bench --benchmark_filter='BM_Structure_|BM_Fh10_Paired' {reps}",
                       ("prepare_frame_ms", "range_graph_ms", "segmentation_ms", "regionlets_ms", "scoring_ms",
                        "ranking_ms", "ratio_wall", "ratio_cpu", "ours_wall_ms", "opencv_wall_ms"))
    out += bench_table(bench_medians(sdir, "lccp_bench"),
                       "lccp_bench: PCL's LCCP (1 thread) against DiscoverStructures at 1 / 2 threads "
                       "(median_cpu_ms: the process's CPU)",
                       f"{data} build/tests/bench/lccp_bench {reps}", ("median_wall_ms", "median_cpu_ms", "segments"))
    out += bench_table(bench_medians(sdir, "objects_bench"), "objects_bench: roles and the object segmentation",
                       f"{data} build/tests/bench/objects_bench {reps}",
                       "auto")
    out += bench_table(bench_medians(sdir, "planes_bench"),
                       "planes_bench: the plane pipelines (0 synthetic room, 1-3 mOSD learn0/20/40; CPU = process)",
                       f"{data} build/tests/bench/planes_bench {reps}", ("clusters",))
    out += bench_table(bench_medians(sdir, "recognition_bench"), "recognition_bench: Recognize with the defaults",
                       f"build/tests/bench/recognition_bench --benchmark_filter='BM_Recognize/models:(10|100)/mode:0/"
                       f"|BM_SiftOnly/double_image:0' {reps}", ("process_cpu_ms", "db_keypoints", "detections",
                                                                "keypoints"))
    return out


def main():
    root, out_path = pathlib.Path(sys.argv[1]), pathlib.Path(sys.argv[2])
    qdir, sdir = root / "quality", root / "speed"
    qm, sm = machine(qdir), machine(sdir)
    lines = ["# Measured results", "",
             "Written by `scripts/bench.sh` (all of it: `scripts/bench.sh`; one half: `scripts/bench.sh quality` or "
             "`scripts/bench.sh speed`); edit the script, not this file. README's \"Measured results\" is the head of "
             "this file, and the ctest test `docs_readme_figures_in_results` checks that every figure of it is here.",
             "", f"- Quality: {describe(qm) if qm else 'not run'}.", f"- Speed: {describe(sm) if sm else 'not run'}.",
             "", "## Summary", ""]
    if qm:
        lines += quality_summary(qdir) + [""]
    if sm:
        lines += speed_summary(sdir) + [""]
    lines += ["## Quality", ""]
    lines += quality_details(qdir) if qm else ["(not run: `scripts/bench.sh quality`)", ""]
    lines += ["## Speed", ""]
    lines += speed_details(sdir) if sm else ["(not run: `scripts/bench.sh speed`)", ""]
    out_path.write_text("\n".join(lines).rstrip() + "\n")


if __name__ == "__main__":
    main()
