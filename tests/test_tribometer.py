"""The tribometer reduction recovers known coefficients from synthetic noisy runs, and its
reported uncertainty matches the scatter of repeated runs."""

import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest

from taichi_lube.tribometer import G, reduce_gates, reduce_run

ENV = {**os.environ, "TI_SKIP_VERSION_CHECK": "ON"}


def synthetic(mu_d, alpha_deg, rng, n=40, noise=2e-4, v0=0.02, T=0.8):
    al = math.radians(alpha_deg)
    a = G * (math.sin(al) - mu_d * math.cos(al))
    t = np.linspace(0, T, n)
    return t, v0 * t + 0.5 * a * t ** 2 + rng.normal(0, noise, n)


@pytest.mark.parametrize("mu_d, alpha", [(0.12, 10.0), (0.22, 15.0), (0.30, 20.0)])   # the paper's three pistons
def test_recovers_known_coefficients_from_noisy_runs(mu_d, alpha):
    rng = np.random.default_rng(int(mu_d * 100))
    t, x = synthetic(mu_d, alpha, rng)
    r = reduce_run(t, x, alpha, alpha_std_deg=0.0)
    assert r.mu_s == pytest.approx(math.tan(math.radians(alpha)), rel=1e-12)
    assert abs(r.mu_d - mu_d) < 4 * r.mu_d_std and r.mu_d_std < 0.01


def test_reported_uncertainty_matches_the_scatter_of_repeated_runs():
    rng = np.random.default_rng(1)
    est, stds = [], []
    for _ in range(400):
        t, x = synthetic(0.2, 15.0, rng)
        r = reduce_run(t, x, 15.0, alpha_std_deg=0.0)
        est.append(r.mu_d)
        stds.append(r.mu_d_std)
    assert np.mean(est) == pytest.approx(0.2, abs=3 * np.std(est) / 20)
    assert np.std(est) == pytest.approx(np.mean(stds), rel=0.15)


def test_gate_timings_give_the_same_answer_as_positions():
    al = math.radians(15.0)
    a = G * (math.sin(al) - 0.2 * math.cos(al))
    v0 = 0.05
    x = np.linspace(0, 0.5, 11)                       # gates every 50 mm
    t = (-v0 + np.sqrt(v0 ** 2 + 2 * a * x)) / a       # exact crossing times
    r = reduce_gates(np.diff(x), np.diff(t), 15.0)
    assert r.mu_d == pytest.approx(0.2, abs=1e-9) and r.v0 == pytest.approx(v0, rel=1e-7)


def tri(tmp_path, body, *args):
    p = tmp_path / "run.csv"
    p.write_text(body)
    return subprocess.run([sys.executable, "-m", "taichi_lube.cli", "tribometer", str(p), *args],
                          capture_output=True, text=True, env=ENV, timeout=120)


def test_cli_json(tmp_path):
    rng = np.random.default_rng(5)
    t, x = synthetic(0.22, 15.0, rng)
    body = "t,x\n" + "".join(f"{a},{b}\n" for a, b in zip(t, x))
    r = tri(tmp_path, body, "--angle", "15", "--json")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert set(out) >= {"mu_s", "mu_d", "mu_s_std", "mu_d_std"}
    assert abs(out["mu_d"] - 0.22) < 4 * out["mu_d_std"]


@pytest.mark.parametrize("body, args, message", [
    ("t,x\n0,0\n0.1,0.001\n0.2,0.004\n", ["--angle", "15"], "too few points: 3"),
    ("t,x\n0,0\n0.2,0.001\n0.1,0.004\n0.3,0.009\n", ["--angle", "15"], "time must increase"),
    ("t,x\n0,0.1\n0.1,0.1\n0.2,0.1\n0.3,0.1\n", ["--angle", "15"], "the body did not move"),
    ("t,x\n0,0\n0.1,0.001\n0.2,0.004\n0.3,0.009\n", ["--angle", "95"], "must lie in (0, 90) deg"),
    ("a,b\n0,0\n", ["--angle", "15"], "expected columns 't, x'"),
])
def test_cli_bad_data(tmp_path, body, args, message):
    r = tri(tmp_path, body, *args)
    assert r.returncode == 2 and message in r.stderr and "Traceback" not in r.stderr
