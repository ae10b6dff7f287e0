"""analysis: saved ethograms into pandas; the metrics and figures of §14.

Notebook use::

    import analysis
    rs = analysis.runs("runs/sweeps/thesis-rc")            # run table from the manifests
    df = rs.where(method="rcrc", beta=0.5).to_pandas()     # filters pushed down to pyarrow
    m = analysis.episode_metrics(df)                       # one row per run and episode
    analysis.mean_band(m, "reward_norm", by="method")      # mean and 95% interval per episode
    analysis.build_report("runs/sweeps/thesis-rc", "report")   # what `ecosim report` does

Only ``learning`` is imported from the project (and ``learning.roughsets`` for the
rough-set views); the rest is numpy, pandas, pyarrow, scipy and matplotlib.
"""

from analysis.load import AnalysisError, AnalysisWarning, RunSet, find_runs, load, read_runs, runs
from analysis.metrics import DANGER_STATES, INSPECT_ACTION, METRICS, episode_metrics, run_outcomes
from analysis.roughsets import ATTRIBUTES, approximations, episode_coverage
from analysis.stats import Comparison, compare, holm, mean_band, t_interval, tail_means

__all__ = [
    "ATTRIBUTES",
    "DANGER_STATES",
    "INSPECT_ACTION",
    "METRICS",
    "AnalysisError",
    "AnalysisWarning",
    "Comparison",
    "RunSet",
    "approximations",
    "build_report",
    "compare",
    "episode_coverage",
    "episode_metrics",
    "find_runs",
    "holm",
    "load",
    "mean_band",
    "panel_figure",
    "panel_frames",
    "read_runs",
    "run_outcomes",
    "runs",
    "t_interval",
    "tail_means",
]


def __getattr__(name: str):
    # matplotlib is imported only when a figure or report is asked for.
    if name in ("panel_figure", "panel_frames"):
        from analysis import figures

        return getattr(figures, name)
    if name == "build_report":
        from analysis.report import build_report

        return build_report
    raise AttributeError(f"module 'analysis' has no attribute {name!r}")
