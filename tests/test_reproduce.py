"""The reproduction report, --quick: every figure written, every number from metrics.json."""

import json

import pytest

from hcvae_app.reproduce import reproduce


@pytest.mark.slow
def test_quick_report(tmp_path):
    m = reproduce(out_dir=tmp_path, quick=True, n_jobs=2, progress=False)
    figs = tmp_path / "reproduction"
    for name in (
        "fig06_loss_vae_point",
        "fig07_loss_cvae_traj",
        "fig08_vae_point_io",
        "fig09_cvae_traj_io",
        "fig10_combination_A",
        "fig11_letters",
        "fig12_letters_x_touches",
        "fig13_14_pen_vs_grinder",
        "fig17_force_information",
        "generalisation_heatmap",
    ):
        assert (figs / f"{name}.png").stat().st_size > 5000, name
    stored = json.loads((figs / "metrics.json").read_text())
    assert stored["quick"] is True and not stored["failed_runs"], stored["failed_runs"]
    page = (tmp_path / "REPRODUCTION.md").read_text()
    # numbers on the page are the metrics' numbers
    f11 = stored["simulation"]["fig11"]
    assert f"{f11['completed']} of {f11['letters']} runs completed" in page
    assert f"{stored['simulation']['fig17']['table'][0]['contact_fraction']:.0%}" in page
    assert "## With and without force information (Fig. 17)" in page and "Verdict" in page
    assert m["wall_time_s"] > 0
