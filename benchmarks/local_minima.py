"""Seed 001 §5 local-minimum study at a chosen size, with its histogram figures.

    python benchmarks/local_minima.py [--tests 300] [--starts 30] [--seed 0] [--png FILE]

Prints the share of tests whose SQP cost from ``u0`` is within 10 % of the best of the random
starts (the seed: 98.6 % of 7000 tests × 300 starts), text histograms of the residual-norm
error (Fig. 15) and of the scaled displacement (Fig. 16), and writes them as a PNG.
"""

from __future__ import annotations

import argparse

import numpy as np

from tiltbench.eval.local_minima import local_minimum_study


def text_histogram(name: str, values: np.ndarray, bins: np.ndarray) -> str:
    """One line per bin: range, count and a bar."""
    counts, edges = np.histogram(values, bins=bins)
    width = max(counts.max(), 1)
    lines = [name]
    for c, lo, hi in zip(counts, edges[:-1], edges[1:], strict=True):
        lines.append(f"  [{lo:6.2f}, {hi:6.2f})  {c:5d}  {'#' * int(40 * c / width)}")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tests", type=int, default=300)
    ap.add_argument("--starts", type=int, default=30)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--png", default="local_minima.png")
    args = ap.parse_args()
    study = local_minimum_study(args.tests, args.starts, seed=args.seed, progress=True)
    ratio = study.cost_u0 / study.cost_best
    print(f"\n{args.tests} tests × {args.starts} random starts")
    print(f"u0 start within 10 % of the best cost: {100 * study.fraction_within(0.10):.1f} % "
          f"(seed 001: 98.6 %); worst ratio {ratio.max():.3f}")
    print(f"max residual-norm error: u0 start {study.residual_u0.max():.2f}, arbitrary start "
          f"{study.residual_arbitrary.max():.2f}, worst start {study.residual_max.max():.2f} "
          f"(seed: 3.5, 7.2, 10.4)\n")
    rbins = np.linspace(0, max(study.residual_max.max(), 1e-3), 11)
    print(text_histogram("Fig. 15 — residual-norm error vs the minimum-residual solution",
                         np.zeros(0), rbins).splitlines()[0])
    for label, vals in (("worst start", study.residual_max), ("arbitrary start",
                        study.residual_arbitrary), ("u0 start", study.residual_u0)):
        print(text_histogram(f" {label}", vals, rbins))
    dbins = np.linspace(0, max(study.displacement_arbitrary.max(), 1e-3), 11)
    print("\nFig. 16 — scaled displacement |u_n − u_n0|")
    for label, vals in (("minimum-residual solution", study.displacement_min_residual),
                        ("arbitrary start", study.displacement_arbitrary),
                        ("u0 start", study.displacement_u0)):
        print(text_histogram(f" {label}", vals, dbins))
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return
    fig, ax = plt.subplots(1, 2, figsize=(11, 4))
    for label, vals in (("worst start", study.residual_max),
                        ("arbitrary start", study.residual_arbitrary),
                        ("u0 start", study.residual_u0)):
        ax[0].hist(vals, bins=rbins, alpha=0.6, label=label, log=True)
    ax[0].set(xlabel="residual-norm error (mixed m/s², rad/s²)", ylabel="tests",
              title="Residual vs minimum-residual solution (cf. seed Fig. 15)")
    for label, vals in (("minimum-residual solution", study.displacement_min_residual),
                        ("arbitrary start", study.displacement_arbitrary),
                        ("u0 start", study.displacement_u0)):
        ax[1].hist(vals, bins=dbins, alpha=0.6, label=label, log=True)
    ax[1].set(xlabel="|u_n − u_n0|", title="Scaled displacement (cf. seed Fig. 16)")
    for a in ax:
        a.legend()
    fig.tight_layout()
    fig.savefig(args.png, dpi=110)
    print(f"\nwrote {args.png}")


if __name__ == "__main__":
    main()
