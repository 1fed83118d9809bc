"""The 10,000-run robustness sweep of docs/sweep.md: ``examples/sweep.toml``
run to a temporary store, summarized as the overall rates and the success
rate by load and model-error bins.

    python -m studies --write sweep --figures   # about 15 minutes on 2 busy cores

Every run has its own seed (``twmr.batch.run_seed``), so the table is the same
on any number of workers.
"""

from __future__ import annotations

import tempfile
from pathlib import Path
from typing import Any

import numpy as np

import twmr
from studies import Part
from studies.markers import ROOT


def report(df: Any) -> str:
    """The summary line and the table of success by model error and load."""
    import pandas as pd

    lines = [
        f"{len(df)} runs: tracked {100 * df['success'].mean():.1f} %, "
        f"fell {100 * df['fallen'].mean():.1f} %, "
        f"median final error {df['final_position_error'].median():.4f} m",
        "",
    ]
    loads = pd.cut(df["load_mass"], np.linspace(0, 5, 6), include_lowest=True)
    errs = pd.cut(df["model_error"], np.linspace(0, 0.2, 5), include_lowest=True)
    table = df.groupby([errs, loads], observed=False)["success"].mean().unstack()
    cols = [f"{max(c.left, 0):g}-{c.right:g} kg" for c in table.columns]
    lines.append("| model error | " + " | ".join(cols) + " |")
    lines.append("| --- |" + " --- |" * len(cols))
    for idx, row in table.iterrows():
        cells = " | ".join(f"{100 * v:.0f} %" for v in row)
        lines.append(f"| {max(100 * idx.left, 0):.0f}-{100 * idx.right:.0f} % | {cells} |")
    return "\n".join(lines)


def _summary(figures: Path | None) -> dict[str, str]:
    space, opts = twmr.batch.load_sweep(ROOT / "examples" / "sweep.toml")
    with tempfile.TemporaryDirectory() as tmp:
        df = twmr.sweep(
            space,
            samples=opts.get("samples"),
            seed=opts.get("seed", 0),
            store=Path(tmp) / "sweep.csv",
            progress=False,
        )
    if figures is not None:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        ax = twmr.batch.plot_success(
            df, x=opts.get("x", "load_mass"), y=opts.get("y", "model_error")
        )
        ax.figure.savefig(figures / "sweep_success.png", dpi=110, bbox_inches="tight")
        plt.close(ax.figure)
    return {"summary": report(df)}


PARTS = (Part("summary", _summary, ("summary",), seconds=900),)
