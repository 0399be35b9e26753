"""The intrinsic study: statistics, the residual analysis, and crazyland intrinsic."""

from __future__ import annotations

import json

import numpy as np
import pytest
from test_error_model import synthetic_flight, with_end

from baselines.error_model import Basis, LinearRate, residuals
from leaderboard.cli import main
from leaderboard.studies import intrinsic as study


def test_reduction_and_mean_intervals():
    """Fails if the paired reduction is not 1 - mean ratio, its interval misses it, or a
    constant array does not give a zero-width interval.
    """
    rng = np.random.default_rng(0)
    base = rng.uniform(0.05, 0.15, (10, 20))
    r = study.reduction_ci(base, 0.5 * base, boot=500)
    assert r["reduction"] == pytest.approx(0.5) and r["ci95"] == pytest.approx([0.5, 0.5])
    noisy = base * rng.uniform(0.3, 0.9, base.shape)
    r = study.reduction_ci(base, noisy, boot=500)
    assert r["ci95"][0] < r["reduction"] < r["ci95"][1]
    assert r["reduction"] == pytest.approx(1 - noisy.mean() / base.mean())
    m = study.mean_ci(np.full((3, 4), 0.02), boot=100)
    assert m["mean_m"] == pytest.approx(0.02) and m["ci95_m"] == pytest.approx([0.02, 0.02])
    with pytest.raises(ValueError, match="paired"):
        study.reduction_ci(base, base[:5])


def test_residual_analysis_traces_a_body_gain():
    """Fails if, on flights whose error has a body-frame gain the spherical basis lacks, the
    cross-validated analysis does not single out the body-frame gain family (and not a
    family that is absent).
    """
    rng = np.random.default_rng(5)
    rate = LinearRate(
        np.array([0.03, -0.02, 0.0]),
        np.array([[0.05, 0.02, 0.0], [-0.01, -0.04, 0.03], [0.0, 0.0, 0.0]]),
        0.0,
    )
    flights = [with_end(synthetic_flight(rng, k), rate, 0.001, rng) for k in range(40)]
    out = residuals.analyse(flights, Basis("spherical", 100, 0.05))
    fam = out["families"]
    assert fam["body_gain"]["explained"] > 0.9
    assert max(v["explained"] for k, v in fam.items() if k != "body_gain") < 0.5
    assert out["heading_regression"]["r2_horizontal"] > 0.5


def test_onboard_cost_is_constant_in_n():
    """Fails if the live update's counted work or state grows with N (it must be O(1)), or the
    naive update's does not (the comparison would be meaningless).
    """
    small, big = study.onboard_cost(10, steps=50), study.onboard_cost(1000, steps=50)
    for k in ("spherical", "rich"):
        assert small["flops_per_step"][k] == big["flops_per_step"][k]
        assert small["state_bytes"][k] == big["state_bytes"][k]
    assert (
        big["flops_per_step"]["naive_N"]["arithmetic"]
        > 50 * small["flops_per_step"]["naive_N"]["arithmetic"]
    )
    assert all(v > 0 for v in big["us_per_step"].values())


def test_intrinsic_command_quick(tmp_path):
    """Fails if crazyland intrinsic does not write its JSON, data files and plots, or if the
    rank it reports for the spherical basis is not 3.
    """
    out = tmp_path / "intrinsic.json"
    assert (
        main(
            [
                "intrinsic",
                "--quick",
                "--sections",
                "rank,onboard,real",
                "--json",
                str(out),
                "--quiet",
            ]
        )
        == 0
    )
    r = json.loads(out.read_text())
    assert r["rank"]["rank"] == 3 and r["rank"]["design_shape"] == [18, 500]
    assert r["rank"]["max_abs_landing_difference_m"] < 1e-9
    assert r["onboard"]["state_bytes"]["spherical"] < 200
    assert r["real"]["flights"] == 5
    for name in (
        "intrinsic_singular_values.csv",
        "intrinsic_singular_values.png",
        "intrinsic_real.csv",
        "intrinsic_landings.csv",
    ):
        assert (tmp_path / name).stat().st_size > 0


def test_intrinsic_bad_input_is_a_one_line_error(tmp_path, capsys):
    """Fails if an unknown section or a missing data folder is not exit 2 with a message."""
    assert main(["intrinsic", "--sections", "rank,nope", "--json", str(tmp_path / "x.json")]) == 2
    assert "unknown nope" in capsys.readouterr().err
    assert (
        main(
            ["intrinsic", "--real-data", str(tmp_path / "none"), "--json", str(tmp_path / "x.json")]
        )
        == 2
    )
    assert "no such folder" in capsys.readouterr().err
