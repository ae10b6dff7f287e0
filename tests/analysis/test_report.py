"""`ecosim report` on a small real sweep: the figures, and report.md numbers that match."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

import analysis

pytestmark = pytest.mark.slow
ROOT = Path(__file__).resolve().parents[2]


def _ecosim(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "ecosim", *args], capture_output=True,
                          text=True, check=False, timeout=180, cwd=ROOT)


@pytest.fixture(scope="module")
def sweep(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A real ecosystem sweep: IRC, RCRC, MC, TOE x 3 seeds, 8 simulated seconds each."""
    tmp = tmp_path_factory.mktemp("report")
    sw = tmp / "sw.yaml"
    sw.write_text(f"name: small\nscenario: {ROOT / 'scenarios' / 'thesis.yaml'}\nduration: 8\n"
                  "seeds: 3\nmethods: {irc: {params: {beta: 0.5}}, rcrc: {params: {beta: 0.5}},\n"
                  "          mc: {}, toe: {}, eoe: {}, random: {}}\n")
    res = _ecosim("sweep", str(sw), "--out", str(tmp / "out"), "--workers", "2")
    assert res.returncode == 0, res.stderr
    return tmp / "out"


@pytest.fixture(scope="module")
def report(sweep: Path) -> Path:
    res = _ecosim("report", str(sweep), "--out", str(sweep.parent / "report"))
    assert res.returncode == 0, res.stderr
    return sweep.parent / "report"


def test_report_draws_the_thesis_figures(report: Path) -> None:
    """Fig. 13 (IRC vs RCRC) and Fig. 17, 19, 21 (the Monte Carlo methods) are PNG files."""
    for name in ("fig13-reward_norm.png", "fig17-reward_norm.png", "fig19-q_norm.png",
                 "fig21-q_rms.png"):
        data = (report / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 5_000
    text = (report / "report.md").read_text()
    assert "![Fig. 13: normalised average reward (IRC, RCRC)](fig13-reward_norm.png)" in text


def test_report_numbers_match_the_metrics(sweep: Path, report: Path) -> None:
    """The RCRC - IRC difference, interval and p in report.md are the metrics' own."""
    m = analysis.episode_metrics(analysis.load(sweep))
    total = int(m.loc[m.method.isin(["irc", "rcrc"]), "episode"].max() + 1)
    a = analysis.tail_means(m[m.method == "rcrc"], "reward_norm", episodes=total)
    b = analysis.tail_means(m[m.method == "irc"], "reward_norm", episodes=total)
    c = analysis.compare(a, b)
    comp = pd.read_csv(report / "comparisons.csv")
    row = comp[(comp.a == "RCRC") & (comp.b == "IRC")].iloc[0]
    assert row["diff"] == pytest.approx(c.diff) and row["p"] == pytest.approx(c.p)
    assert row["low"] == pytest.approx(c.low) and row["n"] == 3
    # Fig. 13 has one panel and one claim here: a family of one, Holm leaves p as it is
    assert row["p_adj"] == pytest.approx(c.p)
    lead, diff = ("RCRC", c.diff) if c.diff >= 0 else ("IRC", -c.diff)
    text = (report / "report.md").read_text()
    line = next(ln for ln in text.splitlines() if "| RCRC − IRC |" in ln)
    assert f"{lead} ahead of" in line and f"by {diff:.4f}" in line
    assert f"paired t over 3 seeds, p = {c.p:.3g}, Holm-adjusted p = {c.p:.3g}" in line
    expected = "contradicts" if (c.p < 0.05 and c.diff < 0) else "agrees"
    assert line.rstrip(" |").split("| ")[-1].startswith(expected)


def test_report_adjusts_a_figure_with_several_claims(report: Path) -> None:
    """Fig. 17's three claims are one Holm family: the adjusted p is Holm's of the three."""
    comp = pd.read_csv(report / "comparisons.csv")
    fig = comp[(comp.figure == 17) & (comp.metric == "reward_norm")]
    assert len(fig) == 3  # TOE > MC, EOE > MC, TOE >= EOE
    assert fig["p_adj"].tolist() == pytest.approx(analysis.holm(fig["p"]).tolist())
    assert (fig["p_adj"] >= fig["p"]).all()


def test_report_compares_every_method_with_random(sweep: Path, report: Path) -> None:
    """"Does anything beat random?": each method against the random arm, Holm-adjusted."""
    text = (report / "report.md").read_text()
    assert "## Does anything beat random?" in text
    vr = pd.read_csv(report / "versus_random.csv")
    assert sorted(vr["method"]) == ["eoe", "irc", "mc", "rcrc", "toe"]
    assert vr["p_adj"].tolist() == pytest.approx(analysis.holm(vr["p"]).tolist())
    m = analysis.episode_metrics(analysis.load(sweep))
    total = int(m.loc[m.method.isin(["irc", "random"]), "episode"].max() + 1)
    c = analysis.compare(
        analysis.tail_means(m[m.method == "irc"], "reward_norm", episodes=total),
        analysis.tail_means(m[m.method == "random"], "reward_norm", episodes=total))
    row = vr[vr.method == "irc"].iloc[0]
    assert row["diff"] == pytest.approx(c.diff) and row["p"] == pytest.approx(c.p)
    beats = row["p_adj"] < 0.05 and row["diff"] > 0
    assert (row["verdict"] == "beats random") == beats


def test_report_states_each_claim(report: Path) -> None:
    """The summary lists the §14 claims found in the runs."""
    text = (report / "report.md").read_text()
    assert "| RCRC >= IRC |" in text and "| TOE > MC |" in text
    assert "## Outcomes per method" in text and "towers_inspected" in text


def test_report_of_a_missing_folder_is_a_clear_error(tmp_path: Path) -> None:
    """A folder that does not exist gives one error line and exit status 2."""
    res = _ecosim("report", str(tmp_path / "nope"))
    assert res.returncode == 2
    assert res.stderr.strip() == (f"error: {tmp_path / 'nope'}: no such file or directory "
                                  "(expected a run or sweep directory)")
