#!/usr/bin/env python3
"""Draws the paper's figures from `certreg eval` CSV files.

For each experiment label in the CSVs, one PNG: a row of panels per value of the fixed
parameter, each row with the optimality ratio (bars), the certification ratio (bars) and the
time per problem (median line, quartile band, log scale) against the swept parameter.

    python3 scripts/plot_eval.py results.csv [more.csv ...] --out docs/figures

Needs matplotlib (Debian: python3-matplotlib).
"""

import argparse
import collections
import csv
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

COLOURS = {"strengthened": "tab:blue", "olsson": "tab:orange", "local": "tab:green",
           "local-identity": "tab:olive"}
LABELS = {"strengthened": "Ours (strengthened)", "olsson": "Olsson", "local": "Local (linear init)",
          "local-identity": "Local (identity init)"}


def read_rows(paths):
    rows = []
    required = {"experiment", "mhat", "sigma", "trial", "method", "cost", "optimal", "certified",
                "gap", "time_us"}
    for path in paths:
        with open(path, newline="") as handle:
            reader = csv.DictReader(handle)
            missing = required - set(reader.fieldnames or [])
            if missing:
                sys.exit(f"{path}: missing columns {sorted(missing)}")
            for row in reader:
                rows.append({"experiment": row["experiment"], "mhat": int(row["mhat"]),
                             "sigma": float(row["sigma"]), "method": row["method"],
                             "optimal": row["optimal"] == "1", "certified": row["certified"] == "1",
                             "time_us": float(row["time_us"])})
    return rows


def plot_experiment(name, rows, swept, out_dir):
    fixed = "sigma" if swept == "mhat" else "mhat"
    methods = [m for m in COLOURS if any(r["method"] == m for r in rows)]
    fixed_values = sorted({r[fixed] for r in rows})
    x_values = sorted({r[swept] for r in rows})
    cells = collections.defaultdict(list)
    for r in rows:
        cells[(r[fixed], r[swept], r["method"])].append(r)

    figure, axes = plt.subplots(len(fixed_values), 3, figsize=(15, 3.6 * len(fixed_values)),
                                squeeze=False)
    positions = np.arange(len(x_values))
    width = 0.8 / max(1, len(methods))
    log_x = swept == "sigma" and min(x_values) > 0 and max(x_values) / min(x_values) >= 100
    for row_index, fixed_value in enumerate(fixed_values):
        optimal_axis, certified_axis, time_axis = axes[row_index]
        for k, method in enumerate(methods):
            optimal, certified, median, low, high, xs = [], [], [], [], [], []
            for x in x_values:
                cell = cells.get((fixed_value, x, method), [])
                if not cell:
                    optimal.append(np.nan)
                    certified.append(np.nan)
                    continue
                optimal.append(100.0 * sum(r["optimal"] for r in cell) / len(cell))
                certified.append(100.0 * sum(r["certified"] for r in cell) / len(cell))
                times = np.array([r["time_us"] for r in cell])
                xs.append(x)
                median.append(np.median(times))
                low.append(np.percentile(times, 25))
                high.append(np.percentile(times, 75))
            offset = positions - 0.4 + width * (k + 0.5)
            colour = COLOURS[method]
            optimal_axis.bar(offset, optimal, width, color=colour, label=LABELS[method])
            certified_axis.bar(offset, certified, width, color=colour, label=LABELS[method])
            time_axis.plot(xs, median, "-o", color=colour, markersize=3, label=LABELS[method])
            time_axis.fill_between(xs, low, high, color=colour, alpha=0.25)
        fixed_text = f"{'sigma' if fixed == 'sigma' else 'm_hat'} = {fixed_value:g}"
        for axis, title in ((optimal_axis, "optimality ratio (%)"),
                            (certified_axis, "certified (%)")):
            axis.set_xticks(positions)
            axis.set_xticklabels([f"{x:g}" for x in x_values], rotation=45 if len(x_values) > 12
                                 else 0)
            axis.set_ylim(0, 105)
            axis.set_title(f"{title}, {fixed_text}")
            axis.set_xlabel("m_hat" if swept == "mhat" else "sigma")
        time_axis.set_yscale("log")
        if log_x:
            time_axis.set_xscale("log")
        time_axis.set_title(f"time (us): median, quartiles, {fixed_text}")
        time_axis.set_xlabel("m_hat" if swept == "mhat" else "sigma")
        time_axis.grid(True, which="both", alpha=0.3)
    axes[0][0].legend(loc="lower right", fontsize=8)
    figure.suptitle(f"certreg eval: {name}")
    figure.tight_layout()
    path = os.path.join(out_dir, f"{name}.png")
    figure.savefig(path, dpi=90)
    plt.close(figure)
    return path


def markdown_tables(rows):
    """One table per experiment: per cell, optimal / certified percentages and median time."""
    lines = []
    by_experiment = collections.defaultdict(list)
    for r in rows:
        by_experiment[r["experiment"]].append(r)
    for name, experiment_rows in sorted(by_experiment.items()):
        methods = [m for m in COLOURS if any(r["method"] == m for r in experiment_rows)]
        cells = collections.defaultdict(list)
        for r in experiment_rows:
            cells[(r["mhat"], r["sigma"], r["method"])].append(r)
        keys = sorted({(r["mhat"], r["sigma"]) for r in experiment_rows})
        lines.append(f"#### {name}\n")
        header = "| m_hat | sigma | n |" + "".join(f" {m}: opt / cert / median us |"
                                                   for m in methods)
        lines.append(header)
        lines.append("|" + "---|" * (3 + len(methods)))
        for m_hat, sigma in keys:
            n = len(cells[(m_hat, sigma, methods[0])])
            line = f"| {m_hat} | {sigma:g} | {n} |"
            for m in methods:
                cell = cells[(m_hat, sigma, m)]
                optimal = 100.0 * sum(r["optimal"] for r in cell) / len(cell)
                certified = 100.0 * sum(r["certified"] for r in cell) / len(cell)
                median = np.median([r["time_us"] for r in cell])
                line += f" {optimal:.0f} / {certified:.0f} / {median:.0f} |"
            lines.append(line)
        lines.append("")
    return "\n".join(lines)


def main():
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("csv", nargs="+", help="CSV files written by certreg eval --csv")
    parser.add_argument("--out", default=".", help="directory for the PNG files")
    parser.add_argument("--x", choices=["mhat", "sigma", "auto"], default="auto",
                        help="swept parameter (auto: the one with more distinct values)")
    parser.add_argument("--markdown", help="also write the per-cell tables to this file")
    args = parser.parse_args()
    os.makedirs(args.out, exist_ok=True)
    rows = read_rows(args.csv)
    if not rows:
        sys.exit("no rows in the CSV files")
    by_experiment = collections.defaultdict(list)
    for r in rows:
        by_experiment[r["experiment"]].append(r)
    for name, experiment_rows in sorted(by_experiment.items()):
        swept = args.x
        if swept == "auto":
            m_hats = {r["mhat"] for r in experiment_rows}
            sigmas = {r["sigma"] for r in experiment_rows}
            swept = "mhat" if len(m_hats) >= len(sigmas) else "sigma"
        print(plot_experiment(name, experiment_rows, swept, args.out))
    if args.markdown:
        with open(args.markdown, "w") as handle:
            handle.write(markdown_tables(rows))
        print(args.markdown)


if __name__ == "__main__":
    main()
