#!/usr/bin/env python3
"""Prints the benchmark records of bench/results/core.jsonl as Markdown tables (for README)."""
import json
import sys

path = sys.argv[1] if len(sys.argv) > 1 else "bench/results/core.jsonl"
records = [json.loads(line) for line in open(path) if line.strip()]


def fmt(v, digits=3):
    if v is None:
        return "-"
    if isinstance(v, float):
        return f"{v:.{digits}g}"
    return str(v)


print("| tets | solver | status | iterations (reach / exact) | CG its | seconds | s / iteration "
      "| element s | solve s | peak RSS MB | volume | stretch | min det J | inverted | handle error |")
print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
for r in records:
    if r["case"] != "bar_bend90_twist90":
        continue
    print(f"| {r['tets']} | {r['solver']} | {r['status']} | {r['iterations']} "
          f"({r['reach_iterations']} / {r['exact_iterations']}) | {r['cg_iterations']} "
          f"| {fmt(r['seconds'])} | {fmt(r['seconds_per_iteration'])} | {fmt(r['element_seconds'])} "
          f"| {fmt(r['solve_seconds'])} | {fmt(r['peak_rss_mb'], 4)} | {fmt(r['volume_ratio'], 5)} "
          f"| {fmt(r['stretch'], 5)} | {fmt(r['min_det'])} | {r['inverted']} "
          f"| {fmt(r['handle_error'], 2)} |")
print()
print("| element work | tets | threads | seconds | tets/s | tets/s per core |")
print("|---|---|---|---|---|---|")
for r in records:
    if r["case"].startswith("elements_"):
        print(f"| {r['case'][9:]} | {r['tets']} | {r['threads']} | {fmt(r['seconds'])} "
              f"| {fmt(r['tets_per_second'])} | {fmt(r['tets_per_second_per_core'])} |")
