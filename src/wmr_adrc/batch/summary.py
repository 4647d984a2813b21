"""The text summary of a study's results: per controller, counts, success rate and the metric's spread."""

from __future__ import annotations

import math

import numpy as np
import pyarrow as pa

from wmr_adrc.batch.study import Study

STATUSES = ("ok", "diverged", "invalid")


def summary_table(table: pa.Table, study: Study | None = None, metric: str | None = None) -> str:
    """Per controller: runs, ok / diverged / invalid, success rate, median / p90 / max of the metric."""
    metric = metric or (study.metric if study else "rmse_after")
    ctrl = np.asarray(table.column("controller").to_pylist(), dtype=object)
    status = np.asarray(table.column("status").to_pylist(), dtype=object)
    vals = table.column(metric).to_numpy(zero_copy_only=False).astype(float)
    names = list(study.controllers) if study else sorted(set(ctrl))
    head = (
        f"{'controller':<10} {'runs':>7} {'ok':>7} {'diverged':>9} {'invalid':>8} {'success':>8}"
        f" {metric + ' median':>18} {'p90':>10} {'max':>10}"
    )
    lines = [head, "-" * len(head)]
    for c in names:
        sel = ctrl == c
        n = int(sel.sum())
        counts = {s: int(np.sum(sel & (status == s))) for s in STATUSES}
        ok = vals[sel & (status == "ok")]
        ok = ok[np.isfinite(ok)]
        stats = (
            [f"{np.median(ok):>18.4f}", f"{np.quantile(ok, 0.9):>10.4f}", f"{ok.max():>10.4f}"]
            if ok.size
            else [f"{'-':>18}", f"{'-':>10}", f"{'-':>10}"]
        )
        rate = 100.0 * counts["ok"] / n if n else math.nan
        lines.append(
            f"{c:<10} {n:>7} {counts['ok']:>7} {counts['diverged']:>9} {counts['invalid']:>8} "
            f"{rate:>7.1f}%" + " " + " ".join(stats)
        )
    return "\n".join(lines)


__all__ = ["STATUSES", "summary_table"]
