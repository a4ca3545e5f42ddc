#!/usr/bin/env python3
"""For each of the paper's findings, in how many study runs (simulator seeds) guider keeps its
direction, and with the paper's criterion p1 < .05 (the one-tailed exact Wilcoxon in the
pre-registered direction, the paper's bold rows).

Usage: scripts/findings.py [--method M --reading R --stability S --labels L] RUN_DIR...
where each RUN_DIR is a `guider study --out` folder (RUN_DIR/evaluation/summary.csv).
Prints a Markdown table. Standard library only.
"""
import argparse
import csv
import sys
from pathlib import Path

# (phase, task, metric, baseline role, the paper's GUIDER-minus-baseline direction, its words)
FINDINGS = [
    ("navigation", "pooled", "stability_pct", "nav", +1,
     "Nav pooled stability: GUIDER > BOIR (paper 100.0 vs 87.0, p2 .006)"),
    ("navigation", "T2", "stability_pct", "nav", +1,
     "Nav T2 stability: GUIDER > BOIR (100.0 vs 71.3)"),
    ("navigation", "T5", "stability_pct", "nav", +1,
     "Nav T5 stability: GUIDER > BOIR (100.0 vs 60.5, p1 .031)"),
    ("navigation", "T3", "stability_pct", "nav", -1,
     "Nav T3 stability: BOIR > GUIDER (92.9 vs 100.0)"),
    ("manipulation", "T4", "stability_pct", "manip", +1,
     "Manip T4 stability: GUIDER > Trajectron (100.0 vs 87.2, p1 .031)"),
    ("manipulation", "T3", "stability_pct", "manip", +1,
     "Manip T3 stability: GUIDER > Trajectron (100.0 vs 68.6)"),
    ("manipulation", "T5", "rtcp_s", "manip", +1,
     "Manip T5 RTCP: GUIDER earlier than Trajectron (23.6 vs 7.8 s, p1 .031)"),
    ("manipulation", "pooled", "stability_pct", "manip", +1,
     "Manip pooled stability: GUIDER > Trajectron (100.0 vs 100.0, p2 .109)"),
]


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--reading", default="first_hold", help="RTCP reading")
    ap.add_argument("--stability", default="first_correct", help="stability clock")
    ap.add_argument("--labels", default="cue", help="label switch")
    ap.add_argument("--method", default="guider",
                    help="GUIDER's readout scored (guider, guider@contains, guider@hold, ...)")
    ap.add_argument("runs", nargs="+", type=Path)
    a = ap.parse_args()
    tables = []
    for run in a.runs:
        f = run / "evaluation" / "summary.csv"
        try:
            with open(f, newline="") as fh:
                tables.append(list(csv.DictReader(fh)))
        except OSError as e:
            print(f"{f}: cannot read: {e}", file=sys.stderr)
            return 2
    baselines = {"nav": set(), "manip": set()}
    for rows in tables:
        for r in rows:
            if r["method_a"] == "guider" and not r["method_b"].startswith("guider@"):
                baselines["nav" if r["phase"] == "navigation" else "manip"].add(r["method_b"])
    print(f"`{a.method}`; RTCP `{a.reading}`, stability `{a.stability}`, labels at the {a.labels}; "
          f"{len(tables)} runs. Each cell: runs keeping the paper's direction / of those, "
          f"runs with p1 < .05 in that direction.\n")
    cols = sorted(baselines["nav"]) + sorted(baselines["manip"])
    print("| finding | " + " | ".join(f"vs {c}" for c in cols) + " |")
    print("|---|" + "---|" * len(cols))
    for phase, task, metric, role, sign, words in FINDINGS:
        cells = []
        for b in cols:
            if b not in baselines[role]:
                cells.append("")
                continue
            kept = sig = n = 0
            for rows in tables:
                reading = a.reading if metric == "rtcp_s" else a.stability
                hit = [r for r in rows if r["method_a"] == a.method and r["method_b"] == b
                       and r["phase"] == phase and r["task"] == task and r["metric"] == metric
                       and r["reading"] == reading and r["labels"] == a.labels]
                if not hit:
                    continue
                r = hit[0]
                n += 1
                diff = float(r["median_a"]) - float(r["median_b"])
                rbs = float(r["r_bs"]) if r["r_bs"] else 0.0
                # The direction: the sign of the rank-biserial r (the medians when every pair ties).
                d = rbs if rbs != 0.0 else diff
                if d * sign > 0:
                    kept += 1
                    p1 = float(r["p1"]) if r["p1"] else 1.0
                    # p1 is one-tailed with GUIDER greater. For a finding in the other direction
                    # the one-tailed p is the lower tail, min(P(W+ <= w), P(W+ >= w)) = p2 / 2
                    # (p2 = 2 * the smaller tail, and the smaller tail is the lower one here).
                    if sign > 0 and p1 < 0.05:
                        sig += 1
                    elif sign < 0 and r["p2"] and float(r["p2"]) / 2 < 0.05:
                        sig += 1
            cells.append(f"{kept}/{n} · {sig}" if n else "–")
        print(f"| {words} | " + " | ".join(cells) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
