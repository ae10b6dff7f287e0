"""The §14 report: Fig. 13-22 as PNG files and ``report.md`` with honest statistics.

For each family of methods found in the runs (IRC/RCRC, AC/ACRC, MC/TOE/EOE) the report
draws the thesis's figures (normalised average reward; for the Monte Carlo methods also
normalised total Q and RMS of Q) and states, per panel, which method is ahead over the
last half of the episodes, by how much, with a 95% interval and a test across seeds
(paired by seed), and whether that agrees with the claims of §14:

* Fig. 13-14: RCRC has "either a higher average reward than IRC, or comparable" (RCRC >= IRC);
* Fig. 15-16: ACRC "had a higher average reward than the AC method" (ACRC > AC);
* Fig. 17-22: "TOE and EOE ... consistently do better than the conventional off-policy
  method" (TOE > MC, EOE > MC) and "TOE ... tends to do better than ... EOE" (TOE >= EOE).

The statistics are declared in docs/experiments.md: the primary test is the paired t-test
across seeds (Wilcoxon signed-rank as a sensitivity check), and the p-values of one figure
(all its panels and claims) are adjusted together by Holm's method.  A ">" claim agrees
when the difference is positive and significant after adjustment (adjusted p < 0.05); a
">=" claim agrees unless the other method is significantly ahead after adjustment.
Claims are judged on the normalised average reward; the Q and RMS figures are described,
not judged (§14 makes no directional claim about them beyond "fairly close together").

When the runs include the ``random`` baseline (and ``q_learning``), both are drawn in
every figure, and a section "Does anything beat random?" compares every method's cell
with random over the same episodes, Holm-adjusted across all those comparisons.

Example::

    >>> from analysis.report import build_report
    >>> result = build_report("runs/sweeps/thesis-rc", "reports/thesis-rc")
    >>> result.markdown.read_text()[:400]
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd

from analysis.figures import Panel, panel_figure, panel_frames, save
from analysis.load import runs as open_runs
from analysis.metrics import METRICS, episode_metrics, run_outcomes
from analysis.stats import Comparison, compare, holm, tail_means
from learning.records import atomic_write_text

__all__ = ["ALPHA", "BASELINES", "CLAIMS", "FAMILIES", "ReportResult", "build_report"]

ALPHA = 0.05
_COLUMNS = ["t", "agent", "s", "a", "q", "r", "size", "charge"]
# Run totals shown from the manifests when the testbed writes them (the ecosystem does).
_OUTCOMES = ("towers_inspected", "bots_lost", "time_in_danger", "swarms_formed",
             "forced_dismounts", "mean_return", "optimal_return", "time_on_target")


@dataclass(frozen=True)
class Claim:
    """``a`` relation ``b`` on the normalised average reward (relation ``>`` or ``>=``)."""

    a: str
    b: str
    relation: str
    text: str


@dataclass(frozen=True)
class Family:
    """Methods compared together, their figures (metric -> (ecosystem, tracker) numbers)."""

    name: str
    methods: tuple[str, ...]
    figures: dict[str, tuple[int, int]]
    claims: tuple[Claim, ...]


FAMILIES: tuple[Family, ...] = (
    Family("rc", ("irc", "rcrc"), {"reward_norm": (13, 14)},
           (Claim("rcrc", "irc", ">=",
                  "RCRC has a higher or comparable average reward than IRC"),)),
    Family("ac", ("ac", "acrc"), {"reward_norm": (15, 16)},
           (Claim("acrc", "ac", ">", "ACRC has a higher average reward than AC"),)),
    Family("mc", ("mc", "toe", "eoe"),
           {"reward_norm": (17, 18), "q_norm": (19, 20), "q_rms": (21, 22)},
           (Claim("toe", "mc", ">", "TOE does better than conventional MC"),
            Claim("eoe", "mc", ">", "EOE does better than conventional MC"),
            Claim("toe", "eoe", ">=", "TOE tends to do better than EOE"))),
)
CLAIMS = tuple(c for f in FAMILIES for c in f.claims)
RANDOM = "random"
BASELINES = (RANDOM, "q_learning")
"""Reference arms drawn beside every family: the uniform-random floor and textbook TD."""


@dataclass
class ReportResult:
    """Files written by :func:`build_report` and the numbers behind them."""

    out: Path
    markdown: Path
    figures: list[Path] = field(default_factory=list)
    comparisons: pd.DataFrame = field(default_factory=pd.DataFrame)
    metrics: pd.DataFrame = field(default_factory=pd.DataFrame)


def _fmt(x: float, digits: int = 4) -> str:
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "n/a"
    return f"{x:+.{digits}f}" if digits else f"{x:g}"


def _p(p: float) -> str:
    if p is None or math.isnan(p):
        return "n/a"
    return f"{p:.3g}" if p >= 1e-4 else "<0.0001"


def verdict(relation: str, c: Comparison) -> str:
    """``agrees`` / ``not shown`` / ``contradicts`` for ``a relation b`` given ``a - b``."""
    p = c.p if math.isnan(c.p_adj) else c.p_adj  # the Holm-adjusted value when there is one
    if math.isnan(p):
        return "untestable"
    significant = p < ALPHA
    if relation == ">":
        if significant and c.diff > 0:
            return "agrees"
        if significant and c.diff < 0:
            return "contradicts"
        return "not shown (no significant difference)"
    if significant and c.diff < 0:
        return "contradicts"
    return "agrees" if (significant and c.diff > 0) else "agrees (comparable)"


def _ahead(a: str, b: str, c: Comparison, metric: str) -> str:
    if math.isnan(c.diff):
        return f"{a} vs {b}: no data"
    if c.test.startswith("none"):
        return f"{a} and {b} equal on every one of {c.n} seeds (no test needed; p = 1)"
    lead, lag, diff = (a, b, c.diff) if c.diff >= 0 else (b, a, -c.diff)
    if math.isnan(c.p):
        return (f"{lead} ahead of {lag} by {diff:.4f} {METRICS.get(metric, metric)} "
                f"(only {c.n} seed(s) with data in both: no interval, no test)")
    lo, hi = (c.low, c.high) if c.diff >= 0 else (-c.high, -c.low)
    p = c.p if math.isnan(c.p_adj) else c.p_adj
    sig = "significant" if p < ALPHA else "not significant"
    adj = f", Holm-adjusted p = {_p(c.p_adj)}" if not math.isnan(c.p_adj) else ""
    wil = f", Wilcoxon p = {_p(c.p_wilcoxon)}" if not math.isnan(c.p_wilcoxon) else ""
    return (f"{lead} ahead of {lag} by {diff:.4f} {METRICS.get(metric, metric)} "
            f"(95% CI {lo:.4f} to {hi:.4f}; {c.test} over {c.n} seeds, p = {_p(c.p)}{adj}{wil}; "
            f"{sig})")


def _effect(c: Comparison) -> str:
    """The standardised effect (d_z paired, Hedges' g otherwise) with its interval."""
    if math.isnan(c.effect):
        return "n/a"
    name = "d_z" if c.test == "paired t" else "g"
    return f"{name} = {c.effect:+.2f} ({c.effect_low:+.2f} to {c.effect_high:+.2f})"


def _compare_tail(ma: pd.DataFrame, mb: pd.DataFrame, metric: str, fraction: float
                  ) -> tuple[Comparison, int]:
    """``a - b`` of two labels' runs over the last ``fraction`` of their common episodes."""
    total = int(max(ma["episode"].max(), mb["episode"].max()) + 1)
    return compare(tail_means(ma, metric, fraction=fraction, episodes=total),
                   tail_means(mb, metric, fraction=fraction, episodes=total)), total


def _adjust(entries: list[dict[str, Any]]) -> None:
    """Holm over one family of comparisons (one figure, or all the "vs random" tests)."""
    for e, p in zip(entries, holm([e["c"].p for e in entries]), strict=True):
        e["c"].p_adj = float(p)


def _labels_of(panel: Panel, method: str) -> list[str]:
    m = panel.metrics
    return list(dict.fromkeys(m.loc[m["method"].astype(str) == method, "label"].astype(str)))


def build_report(path: str | Path, out: str | Path | None = None, *,
                 fraction: float = 0.5, dpi: int = 110) -> ReportResult:
    """Read the runs under ``path``; write figures, ``report.md`` and CSVs to ``out``.

    Args:
        path: a sweep directory (or any directory of runs).
        out: where to write (default ``<path>/report``).
        fraction: share of the episodes at the end over which methods are compared.
        dpi: resolution of the PNG files.
    """
    root = Path(path)
    rs_all = open_runs(root)  # refuses a missing or empty folder before anything is written
    out = Path(out) if out is not None else root / "report"
    out.mkdir(parents=True, exist_ok=True)
    sweep = _sweep_manifest(root)
    rs = rs_all.where(status="complete")
    table = rs.runs
    reward_range = tuple(sweep.get("reward_range", (0.0, 1.0)))
    df = rs.to_pandas(columns=_COLUMNS)
    metrics = episode_metrics(df, reward_range=reward_range) if len(df) else pd.DataFrame()
    panels = panel_frames(metrics, table, sweep.get("grid") or None) if len(metrics) else []
    kind = str(table["kind"].iloc[0]) if len(table) else "ecosystem"
    if len(metrics):
        _write_metrics(out / "metrics.csv", metrics, table)
    n_fail = int((rs_all.runs["status"] != "complete").sum())
    lines = _header(sweep, root.name, table, metrics, n_fail=n_fail, kind=kind,
                    fraction=fraction, reward_range=reward_range)
    ctx = _Figures(out, dpi, fraction, panels, {"ecosystem": 0, "tracker": 1}.get(kind))
    present = set(table["method"].astype(str)) if len(table) else set()
    families, baselines = _families(present)
    rows: list[dict[str, Any]] = []
    for fam in families:
        methods = [m for m in fam.methods if m in present]
        drawn = methods + ([b for b in baselines if b not in methods]
                           if fam.name != "other" else [])
        for metric, numbers in fam.figures.items():
            fig_lines, fig_rows = _figure(ctx, fam, metric, numbers, methods, drawn)
            lines += fig_lines
            rows += fig_rows
    comp = pd.DataFrame(rows)
    if len(comp):
        atomic_write_text(out / "comparisons.csv", comp.to_csv(index=False))
        lines += _claims_summary(comp)
    if RANDOM in present and panels:
        beat_lines, beat = _versus_random(panels, table, fraction)
        lines += beat_lines
        if len(beat):
            atomic_write_text(out / "versus_random.csv", beat.to_csv(index=False))
    if len(metrics):
        lines += _outcomes(metrics, table, fraction)
    md = out / "report.md"
    atomic_write_text(md, "\n".join(lines) + "\n")
    return ReportResult(out, md, ctx.written, comp, metrics)


def _sweep_manifest(root: Path) -> dict[str, Any]:
    """The sweep's ``sweep.json`` (name, description, grid, reward range), or ``{}``."""
    if not (root / "sweep.json").is_file():
        return {}
    from analysis.load import read_json

    return read_json(root / "sweep.json", "sweep manifest")


def _write_metrics(path: Path, metrics: pd.DataFrame, table: pd.DataFrame) -> None:
    """``metrics.csv``: the per-episode metrics with each run's label beside its id."""
    labelled = metrics.copy()
    labelled.insert(3, "label", labelled["run"].astype(str).map(table.set_index("run")["label"]))
    atomic_write_text(path, labelled.to_csv(index=False))


def _header(sweep: dict[str, Any], name: str, table: pd.DataFrame, metrics: pd.DataFrame, *,
            n_fail: int, kind: str, fraction: float, reward_range: tuple) -> list[str]:
    """The title, the description and the list saying what was compared and how."""
    lines = [f"# Report: {sweep.get('name', name)}", ""]
    if sweep.get("description"):
        lines += [sweep["description"].strip(), ""]
    seeds = sorted(table["seed"].dropna().unique().tolist()) if len(table) else []
    shown = ", ".join(map(str, seeds[:12])) + (" ..." if len(seeds) > 12 else "")
    per_run = metrics.groupby("run", observed=True)["episode"].max() + 1 if len(metrics) else None
    n_ep = int(per_run.max()) if per_run is not None else 0
    n_short = int((per_run < n_ep).sum()) if per_run is not None else 0
    return lines + [
        f"- runs: {len(table)} complete, {n_fail} not complete (excluded); kind: {kind}",
        f"- seeds per cell: {len(seeds)} ({shown})",
        (f"- episodes compared: the last {fraction:.0%} of {n_ep} episodes; {n_short} run(s) "
         "end early (an episode without any decision, e.g. no swarm left or no motion seen, "
         "writes no file), and a run without data in the compared stretch drops out (the "
         "tests count the seeds compared)"),
        f"- reward range used for normalising: [{reward_range[0]:g}, {reward_range[1]:g}]",
        ("- per panel: mean across seeds with a 95% t-interval band; differences are "
         "a - b of each seed's mean over the compared episodes, paired by seed. Primary "
         "test: paired t, two-sided; Wilcoxon signed-rank as a sensitivity check; effect "
         "size d_z = mean / sd of the paired differences, with a 95% interval (noncentral "
         f"t). Correction: Holm across every comparison of a figure (its panels and claims); "
         f"verdicts use the adjusted p < {ALPHA} (docs/experiments.md)."),
        ("- dependence: panels that share an arm are not independent tests. An arm that "
         "does not take a panel axis (RCRC has no alpha; random and q_learning take no "
         "axis) is the same runs in every panel it is drawn in, so two panels agreeing "
         "through it are not two confirmations. Holm's adjustment stays valid under any "
         "dependence."),
        ("- metric definitions: docs/experiments.md (normalised average reward, normalised "
         "total Q, RMS of Q)."),
        "",
    ]


def _families(present: set[str]) -> tuple[list[Family], list[str]]:
    """The families with two or more methods in the runs (plus "other"), and the baselines."""
    families = [f for f in FAMILIES if len(present & set(f.methods)) >= 2]
    baselines = [b for b in BASELINES if b in present] if families else []
    others = sorted(present - {m for f in families for m in f.methods} - set(baselines))
    if others:
        families.append(Family("other", tuple(others), {"reward_norm": (0, 0)}, ()))
    return families, baselines


@dataclass
class _Figures:
    """What every figure section of one report shares, and the figure files written."""

    out: Path
    dpi: int
    fraction: float
    panels: list[Panel]
    testbed: int | None  # index into Family.figures' (ecosystem, tracker) numbers
    written: list[Path] = field(default_factory=list)


def _title(fam: Family, metric: str, num: int | None, methods: list[str]) -> tuple[str, str]:
    """(file name, heading) of one figure."""
    name = f"fig{num}-{metric}.png" if num else f"{fam.name}-{metric}.png"
    who = ", ".join(m.upper() for m in methods)
    if num:
        return name, f"Fig. {num}: {METRICS[metric]} ({who})"
    if fam.name == "other":  # methods of no thesis figure (a single run, a user's)
        return name, f"{who}: {METRICS[metric]}"
    return name, f"{fam.name.upper()} methods: {METRICS[metric]} ({who})"


def _pairs(fam: Family, metric: str, methods: list[str]) -> list[tuple[str, str, Claim | None]]:
    """(a, b, claim) compared in a figure: its claims, else every pair of its methods."""
    claims = fam.claims if metric == "reward_norm" else ()
    pairs = [(c.a, c.b, c) for c in claims] or [
        (methods[i], methods[j], None) for i in range(len(methods))
        for j in range(i + 1, len(methods))]
    if metric != "reward_norm":  # described, not judged: the claims' pairs without verdict
        pairs = [(c.a, c.b, None) for c in fam.claims] or pairs
    return pairs


def _figure(ctx: _Figures, fam: Family, metric: str, numbers: tuple[int, int],
            methods: list[str], drawn: list[str]) -> tuple[list[str], list[dict[str, Any]]]:
    """One figure's section: the PNG, its table of comparisons, and the rows behind it."""
    num = None if ctx.testbed is None or fam.name == "other" else numbers[ctx.testbed]
    name, heading = _title(fam, metric, num, methods)
    fam_panels = [Panel(p.coords, p.metrics[p.metrics["method"].astype(str).isin(drawn)])
                  for p in ctx.panels]
    fam_panels = [p for p in fam_panels if len(p.metrics)]
    if not fam_panels or fam_panels[0].metrics[metric].isna().all():
        return [f"## {heading}", "", f"No {METRICS[metric]} in these runs.", ""], []
    order = [lab for m in drawn for p in fam_panels for lab in _labels_of(p, m)]
    fig = panel_figure(fam_panels, metric, title=heading, labels=list(dict.fromkeys(order)))
    save(fig, ctx.out / name, dpi=ctx.dpi)
    ctx.written.append(ctx.out / name)
    lines = [f"## {heading}", "", f"![{heading}]({name})", "",
             "| panel | comparison | ahead, by how much (95% CI), test | effect size "
             "(95% CI) | §14 claim | verdict (adjusted) |",
             "|---|---|---|---|---|---|"]
    entries = _entries(fam_panels, _pairs(fam, metric, methods), metric, ctx.fraction)
    _adjust(entries)  # Holm across the figure's panels and claims
    rows = []
    for e in entries:
        la, lb, claim, c = e["la"], e["lb"], e["claim"], e["c"]
        v = verdict(claim.relation, c) if claim else "—"
        ctext = f"{la} {claim.relation} {lb}" if claim else "(no claim)"
        lines.append(f"| ({e['letter']}) {e['panel'].title} | {la} − {lb} | "
                     f"{_ahead(la, lb, c, metric)} | {_effect(c)} | {ctext} | {v} |")
        rows.append({"figure": num, "metric": metric, "panel": e["letter"],
                     "coords": json.dumps(e["panel"].coords), "a": la, "b": lb,
                     "claim": ctext, "verdict": v, "episodes": e["total"], **c.to_dict()})
    return lines + [""], rows


def _entries(panels: list[Panel], pairs: list[tuple[str, str, Claim | None]], metric: str,
             fraction: float) -> list[dict[str, Any]]:
    """Every comparison of a figure: each panel (a), (b), ..., each pair, each label pair."""
    entries: list[dict[str, Any]] = []
    for i, panel in enumerate(panels):
        letter = chr(ord("a") + i)
        label = panel.metrics["label"].astype(str)
        for a, b, claim in pairs:
            for la in _labels_of(panel, a):
                for lb in _labels_of(panel, b):
                    c, total = _compare_tail(panel.metrics[label == la],
                                             panel.metrics[label == lb], metric, fraction)
                    entries.append({"letter": letter, "panel": panel, "la": la, "lb": lb,
                                    "claim": claim, "c": c, "total": total})
    return entries


def _claims_summary(comp: pd.DataFrame) -> list[str]:
    """Per §14 claim: how many panels agree with it, do not show it, contradict it."""
    judged = comp[comp["verdict"] != "—"]
    if not len(judged):
        return []
    lines = ["## Summary of the §14 claims", "",
             "| claim | panels agreeing | not shown | contradicting |", "|---|---|---|---|"]
    for claim, g in judged.groupby("claim", sort=False):
        n = len(g)
        agree = int(g["verdict"].str.startswith("agrees").sum())
        contra = int((g["verdict"] == "contradicts").sum())
        lines.append(f"| {claim} | {agree}/{n} | {n - agree - contra}/{n} | {contra}/{n} |")
    return lines + [""]


def _cell_name(label: str, runs: pd.Series, table: pd.DataFrame) -> str:
    """``"RCRC (beta=0.1)"``: the label and the parameters of its cell."""
    cells = table.set_index("run").loc[runs.unique(), "cell"].astype(str).unique()
    try:
        cell = json.loads(cells[0]) if len(cells) == 1 else {}
    except (TypeError, ValueError):
        cell = {}
    params = ", ".join(f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}"
                       for k, v in cell.items())
    return f"{label} ({params})" if params else label


def _versus_random(panels: list[Panel], table: pd.DataFrame, fraction: float
                   ) -> tuple[list[str], pd.DataFrame]:
    """Every method's cell against the random arm (each set of runs once), Holm-adjusted."""
    metric = "reward_norm"
    entries: list[dict[str, Any]] = []
    seen: set[tuple] = set()
    for panel in panels:
        m = panel.metrics
        rand = m[m["method"].astype(str) == RANDOM]
        if not len(rand):
            continue
        for la in dict.fromkeys(m.loc[m["method"].astype(str) != RANDOM, "label"].astype(str)):
            ma = m[m["label"].astype(str) == la]
            key = (la, tuple(sorted(ma["run"].astype(str).unique())))
            if key in seen:  # an arm without this panel's axis: the same runs again
                continue
            seen.add(key)
            c, total = _compare_tail(ma, rand, metric, fraction)
            entries.append({"name": _cell_name(la, ma["run"].astype(str), table), "label": la,
                            "method": str(ma["method"].iloc[0]), "c": c, "total": total})
    if not entries:
        return [], pd.DataFrame()
    _adjust(entries)
    lines = ["## Does anything beat random?", "",
             (f"Each method's cell against the uniform-random controller (`random`, same "
              f"seeds), {METRICS[metric]} over the last {fraction:.0%} of the episodes: "
              "paired t, Holm-adjusted across all the comparisons of this section (each "
              "set of runs once: an arm drawn in several panels is tested once). With n "
              "seeds the smallest two-sided Wilcoxon p is 2/2^n (0.0625 for 5 seeds), so "
              "the sensitivity check cannot reach 0.05 below 6 seeds."), "",
             "| method (cell) | − random, by how much (95% CI), test | effect size (95% CI) "
             "| verdict (adjusted) |",
             "|---|---|---|---|"]
    rows = []
    for e in entries:
        c = e["c"]
        p = c.p_adj
        if math.isnan(p):
            v = "untestable"
        elif p < ALPHA:
            v = "beats random" if c.diff > 0 else "worse than random"
        else:
            v = "not distinguishable from random"
        lines.append(f"| {e['name']} | {_ahead(e['label'], 'RANDOM', c, metric)} "
                     f"| {_effect(c)} | {v} |")
        rows.append({"cell": e["name"], "method": e["method"], "verdict": v,
                     "episodes": e["total"], **c.to_dict()})
    beat = pd.DataFrame(rows)
    n_beat = int((beat["verdict"] == "beats random").sum())
    n_worse = int((beat["verdict"] == "worse than random").sum())
    lines += ["", (f"Summary: {n_beat} of {len(beat)} cells beat random, {n_worse} do worse, "
                   f"{len(beat) - n_beat - n_worse} are not distinguishable from it (adjusted "
                   f"p < {ALPHA})."), ""]
    return lines, beat


def _outcomes(metrics: pd.DataFrame, table: pd.DataFrame, fraction: float) -> list[str]:
    """A table of per-method outcomes (last part of the episodes, mean over runs)."""
    cols = [c for c in ("reward_norm", "inspections", "danger_fraction", "size_mean",
                        "charge_mean", "agents") if c in metrics and metrics[c].notna().any()]
    labels = metrics["run"].astype(str).map(table.set_index("run")["label"])
    lines = ["## Outcomes per method", "",
             (f"Mean over runs of each run's mean over the last {fraction:.0%} of its episodes"
              " (per episode), and the run totals from the manifests."), ""]
    rows = []
    for lab, g in metrics.groupby(labels, sort=True):
        row = {"method": lab, "runs": g["run"].nunique()}
        for c in cols:
            one_run_per_seed = g["seed"].nunique() == g["run"].nunique()
            row[c] = (tail_means(g, c, fraction=fraction).mean() if one_run_per_seed
                      else g.groupby("run", observed=True)[c].mean().mean())
        rows.append(row)
    outc = run_outcomes(table)
    if len(outc):
        outc["label"] = outc["run"].map(table.set_index("run")["label"])
        preferred = [c for c in _OUTCOMES if c in outc.columns]
        keep = preferred or [c for c in outc.columns if c not in (
            "run", "method", "seed", "label", "episodes", "rows", "sim_time")
            and pd.api.types.is_numeric_dtype(outc[c])][:6]
        means = outc.groupby("label")[keep].mean()
        for row in rows:
            for c in keep:
                row[c] = (means.loc[row["method"], c] if row["method"] in means.index
                          else float("nan"))
    frame = pd.DataFrame(rows)
    header = "| " + " | ".join(frame.columns) + " |"
    lines += [header, "|" + "---|" * len(frame.columns)]
    for _, r in frame.iterrows():
        cells = (f"{v:.4g}" if isinstance(v, float) else str(v) for v in r)
        lines.append("| " + " | ".join(cells) + " |")
    lines.append("")
    return lines
