"""The console script and the Taichi runtime owner, through real subprocesses."""

import os
import re
import subprocess
import sys

import pytest

ENV = {**os.environ, "TI_SKIP_VERSION_CHECK": "ON"}


def cli(*args):
    return subprocess.run([sys.executable, "-m", "taichi_lube.cli", *args], capture_output=True,
                          text=True, env=ENV, timeout=300)


def test_run_prints_a_demo_whose_backends_agree():
    r = cli("demo", "--grid", "48x13", "--quiet", "--threads", "1")
    assert r.returncode == 0, r.stderr
    assert "[Taichi]" not in r.stdout          # the runtime keeps Taichi's banners out
    rows = {m.group(1): float(m.group(2)) for m in re.finditer(r"^(taichi|scipy)\s+([\d.]+)", r.stdout, re.M)}
    assert set(rows) == {"taichi", "scipy"} and rows["taichi"] == pytest.approx(rows["scipy"], rel=1e-6)
    diff = float(re.search(r"p_max = ([\d.e+-]+)", r.stdout).group(1))
    assert diff < 1e-7


@pytest.mark.parametrize("args, message", [
    (["demo", "--grid", "2x9"], "--grid '2x9': expected two node counts NxM"),
    (["demo", "--arch", "tpu"], "arch='tpu': expected one of cpu, cuda, vulkan, metal, gpu"),
    (["demo", "--threads", "0"], "threads=0: expected a positive whole number"),
    (["fly"], "invalid choice: 'fly'"),
])
def test_cli_errors_are_one_line_with_nonzero_exit(args, message):
    r = cli(*args)
    assert r.returncode != 0
    assert message in r.stderr
    assert "Traceback" not in r.stderr


def test_missing_gpu_backend_is_a_clear_error_not_a_silent_fallback():
    code = ("from taichi_lube import runtime\n"
            "runtime.configure(arch='cuda')\n"
            "try:\n    runtime.ensure_init()\nexcept RuntimeError as e:\n    print('ERR', e)\n"
            "else:\n    print('OK', runtime.current().arch)\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=ENV, timeout=120)
    out = r.stdout.strip()
    # on a machine with CUDA the runtime must really be on cuda; elsewhere it must say so
    assert out == "OK cuda" or (out.startswith("ERR could not start Taichi with arch='cuda'") and "arch='cpu'" in out)


def test_runtime_reads_its_environment(tmp_path):
    code = ("from taichi_lube import runtime\nimport taichi as ti\ncfg = runtime.ensure_init()\n"
            "print(cfg.arch, cfg.threads, cfg.cache_dir == %r, ti.lang.impl.current_cfg().default_fp)\n"
            % str(tmp_path / "cache"))
    env = {**ENV, "TAICHI_LUBE_THREADS": "1", "TAICHI_LUBE_CACHE": str(tmp_path / "cache")}
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=120)
    assert r.returncode == 0, r.stderr
    assert r.stdout.split() == ["cpu", "1", "True", "f64"]
    assert (tmp_path / "cache").is_dir()
