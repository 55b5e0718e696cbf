"""The paper-reproduction notebook runs end to end (quick variant) and its outputs are kept
cleared."""

from notebooks import MARKS, execute

pytestmark = MARKS


def test_notebook_executes(tmp_path, monkeypatch):
    run = execute(
        "01_paper_reproduction.ipynb",
        monkeypatch,
        tmp_path,
        timeout=300,
        AIRSHIP_NOTEBOOK_QUICK="1",
    )
    if run.here:  # the docs' build runs it in a folder of its own
        assert (tmp_path / "paper_figures" / "comparison.md").exists()
        assert (tmp_path / "paper_figures" / "own_run.csv").exists()
    assert "fig12_gust_rates.png" in run.text and "pitch at 300 s" in run.text
