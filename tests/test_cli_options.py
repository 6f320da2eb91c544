"""The CLI's ecosystem options: --version, shell completion, --print-config (no run),
--threads, the exit-code table in --help, bracketed help text kept."""
import yaml

from conftest import CONFIGS, run_mdsph


def test_version():
    from mdsph import code_version

    r = run_mdsph("--version")
    assert r.returncode == 0 and r.stdout.strip() == f"mdsph {code_version()}"


def test_completion_is_available():
    r = run_mdsph("--help")
    assert r.returncode == 0
    assert "--install-completion" in r.stdout and "--show-completion" in r.stdout
    # the exit codes are in the top-level help, from mdsph.errors.EXIT_CODES
    from mdsph.errors import EXIT_CODES

    flat = " ".join(r.stdout.split())
    for code in EXIT_CODES:
        assert f" {code} " in flat


def test_print_config_prints_the_resolved_config_and_runs_nothing(tmp_path):
    out = tmp_path / "never"
    r = run_mdsph("--print-config", "simulate", CONFIGS / "sph" / "plate2d_heat.yaml", "--out", out,
                  "--set", "time.end=750.0")
    assert r.returncode == 0, r.stderr
    doc = yaml.safe_load(r.stdout)
    assert doc["time"]["end"] == 750.0 and doc["name"] == "plate2d_heat"
    assert "numerics" in doc and "chunk_steps" in doc["numerics"]        # defaults filled in
    assert not out.exists()
    bad = run_mdsph("--print-config", "simulate", CONFIGS / "sph" / "plate2d_heat.yaml", "--set", "time.ends=1")
    assert bad.returncode == 2 and "time.ends" in bad.stderr


def test_threads_option_reaches_the_run(tmp_path):
    r = run_mdsph("--threads", "1", "simulate", CONFIGS / "sph" / "rod1d_heat.yaml", "--out", tmp_path / "o",
                  "--quiet", "--set", "output_vtu=false", "--set", "numerics.threads=2")
    assert r.returncode == 0, r.stderr
    import json

    assert json.loads((tmp_path / "o" / "summary.json").read_text())["results"]["threads"] == 1


def test_help_text_is_printed_as_written():
    """No rich markup: bracketed text in help ("[--threads N]", "[[a b]]") is kept."""
    from cli.app import app

    assert app.rich_markup_mode is None
    r = run_mdsph("--help")
    flat = " ".join(r.stdout.split())
    assert "mdsph [--threads N] [--print-config] STAGE CONFIG.yaml [--out DIR] [--set dotted.key=value ...]" in flat


def test_a_bad_threads_environment_variable_is_refused_with_one_message(tmp_path):
    """MDSPH_THREADS='' is unset; 'abc' or '0' used to reach numba as NUMBA_NUM_THREADS and end
    in an internal error with a traceback."""
    import os
    import subprocess

    from conftest import MDSPH

    def run(value):
        env = dict(os.environ, MDSPH_THREADS=value)
        env.pop("NUMBA_NUM_THREADS", None)
        return subprocess.run([str(MDSPH), "simulate", str(CONFIGS / "sph" / "rod1d_heat.yaml"), "--out",
                               str(tmp_path / f"o{value!r}"), "--quiet", "--set", "output_vtu=false"],
                              capture_output=True, text=True, env=env, timeout=300)

    assert run("").returncode == 0
    for bad in ("abc", "0"):
        r = run(bad)
        assert r.returncode == 2, r.stderr
        assert f"MDSPH_THREADS={bad!r}" in r.stderr and "positive integer" in r.stderr
        assert "Traceback" not in r.stderr
