"""Summarize a robustness sweep's store as Markdown: overall rates and the
success rate by load and model-error bins.

Run: python scripts/sweep_report.py sweep-results.parquet
"""

from __future__ import annotations

import sys

import numpy as np
import pandas as pd


def main(path: str) -> None:
    df = pd.read_parquet(path) if path.endswith(".parquet") else pd.read_csv(path)
    print(
        f"{len(df)} runs: tracked {100 * df['success'].mean():.1f} %, "
        f"fell {100 * df['fallen'].mean():.1f} %, "
        f"median final error {df['final_position_error'].median():.4f} m\n"
    )
    loads = pd.cut(df["load_mass"], np.linspace(0, 5, 6), include_lowest=True)
    errs = pd.cut(df["model_error"], np.linspace(0, 0.2, 5), include_lowest=True)
    table = df.groupby([errs, loads], observed=False)["success"].mean().unstack()
    cols = [f"{max(c.left, 0):g}-{c.right:g} kg" for c in table.columns]
    print("| model error | " + " | ".join(cols) + " |")
    print("| --- |" + " --- |" * len(cols))
    for idx, row in table.iterrows():
        cells = " | ".join(f"{100 * v:.0f} %" for v in row)
        print(f"| {max(100 * idx.left, 0):.0f}-{100 * idx.right:.0f} % | {cells} |")


if __name__ == "__main__":
    main(sys.argv[1])
