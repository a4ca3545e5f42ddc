#!/usr/bin/env python3
"""The paper's Table "Paired intent prediction results" beside guider's, from a `guider evaluate`
summary.csv, for one reading (docs/reproduction.md).

Usage: scripts/paper_table.py [--method guider] [--reading first_hold] [--stability first_correct]
                              [--labels cue] SUMMARY.csv
Standard library only.
"""
import argparse
import csv
import sys

# The paper's table: (phase, task) -> (RTCP GUIDER, RTCP baseline, p, stability GUIDER,
# stability baseline, p), as printed.
PAPER = {
    ("navigation", "T1"): ("56.4 ± 0.5", "63.9 ± 2.5", ".312/.156/−0.60", "95.1 ± 2.8", "87.0 ± 2.8", ".312/.156/+0.60"),
    ("navigation", "T2"): ("63.6 ± 10.1", "59.8 ± 6.4", ".062/.031/+1.00", "100.0 ± 0.0", "71.3 ± 16.0", ".125/.062/+1.00"),
    ("navigation", "T3"): ("69.3 ± 3.3", "71.2 ± 4.1", ".125/.062/−0.87", "92.9 ± 0.6", "100.0 ± 0.0", ".062/.031/−1.00"),
    ("navigation", "T4"): ("41.5 ± 9.8", "42.9 ± 9.6", ".062/.031/−1.00", "100.0 ± 0.0", "97.7 ± 2.3", ".250/.125/+1.00"),
    ("navigation", "T5"): ("40.6 ± 5.6", "74.0 ± 5.9†", "–", "100.0 ± 0.0", "60.5 ± 4.4", ".062/.031/+1.00"),
    ("navigation", "pooled"): ("–", "–", "–", "100.0 ± 0.0", "87.0 ± 13.0", ".006/.003/+0.68"),
    ("manipulation", "T1"): ("18.8 ± 1.8", "17.5 ± 4.6", ".125/.062/+0.87", "93.9 ± 6.1", "97.9 ± 2.1", ".875/.438/−0.20"),
    ("manipulation", "T2"): ("12.0 ± 4.0", "9.5 ± 1.3", ".125/.062/+0.87", "100.0 ± 0.0", "100.0 ± 0.0", "–"),
    ("manipulation", "T3"): ("4.0 ± 1.8", "6.2 ± 4.6", ".188/.094/−0.73", "100.0 ± 0.0", "68.6 ± 31.5", ".625/.312/+0.30"),
    ("manipulation", "T4"): ("12.2 ± 1.2", "13.3 ± 2.0", ".625/.312/−0.33", "100.0 ± 0.0", "87.2 ± 6.6", ".062/.031/+1.00"),
    ("manipulation", "T5"): ("23.6 ± 3.5", "7.8 ± 3.6", ".062/.031/+1.00", "100.0 ± 0.0", "100.0 ± 0.0", "–"),
    ("manipulation", "pooled"): ("–", "–", "–", "100.0 ± 0.0", "100.0 ± 0.0", ".109/.054/+0.38"),
}
TASKS = ["T1", "T2", "T3", "T4", "T5", "pooled"]


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--method", default="guider")
    ap.add_argument("--reading", default="first_hold")
    ap.add_argument("--stability", default="first_correct")
    ap.add_argument("--labels", default="cue")
    ap.add_argument("--phase", default=None, help="navigation or manipulation (default both)")
    ap.add_argument("summary")
    a = ap.parse_args()
    try:
        with open(a.summary, newline="") as f:
            rows = list(csv.DictReader(f))
    except OSError as e:
        print(f"{a.summary}: cannot read: {e}", file=sys.stderr)
        return 2

    def cell(r):
        return f"{float(r['median_a']):.1f} ± {float(r['mad_a']):.1f}", \
            f"{float(r['median_b']):.1f} ± {float(r['mad_b']):.1f}", \
            ("–" if not r["p2"] else
             f"{float(r['p2']):.3f}/{float(r['p1']):.3f}/{float(r['r_bs']):+.2f}".replace("0.", ".", 2)), r["n"]

    for phase in ["navigation", "manipulation"]:
        if a.phase and phase != a.phase:
            continue
        baselines = sorted({r["method_b"] for r in rows
                            if r["phase"] == phase and r["method_a"] == a.method
                            and not r["method_b"].startswith("guider")})
        if not baselines:
            continue
        print(f"\n**{phase.capitalize()}** (`{a.method}`; RTCP `{a.reading}`, stability "
              f"`{a.stability}`, labels at the {a.labels}). Paper's baseline: "
              f"{'BOIR' if phase == 'navigation' else 'Robot Trajectron'}.\n")
        print("| task | source | n | RTCP GUIDER | RTCP baseline | p₂/p₁/r | stability GUIDER | "
              "stability baseline | p₂/p₁/r |")
        print("|---|---|---|---|---|---|---|---|---|")
        for t in TASKS:
            p = PAPER[(phase, t)]
            print(f"| {t} | paper | {25 if t == 'pooled' else 5} | " + " | ".join(p) + " |")
            for b in baselines:
                def get(metric, reading):
                    for r in rows:
                        if (r["phase"] == phase and r["task"] == t and r["method_a"] == a.method
                                and r["method_b"] == b and r["metric"] == metric
                                and r["reading"] == reading and r["labels"] == a.labels):
                            return r
                    return None
                rt, st = get("rtcp_s", a.reading), get("stability_pct", a.stability)
                if rt is None or st is None:
                    continue
                r0, r1, rp, n = cell(rt)
                s0, s1, sp, _ = cell(st)
                print(f"| {t} | guider vs {b} | {n} | {r0} | {r1} | {rp} | {s0} | {s1} | {sp} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
