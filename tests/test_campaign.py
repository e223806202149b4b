"""The Snakemake campaign end to end: a tiny matrix, dry runs, bad configs.

The tiny campaign (.test/config/config.yaml: 2 liquids x N = 4, 5, 3 periods in a small tank)
runs through ``python -m snakemake`` in a temporary folder, about 30 s here.
"""
import os
import shutil
import subprocess
import sys

import pandas as pd
import pytest

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SNAKEFILE = os.path.join(REPO, "Snakefile")


def snakemake(workdir, *args, timeout=600):
    env = dict(os.environ, OMP_WAIT_POLICY="passive")
    cmd = [sys.executable, "-m", "snakemake", "--snakefile", SNAKEFILE, "--directory", str(workdir),
           *args]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, env=env)


@pytest.fixture(scope="module")
def tiny_campaign(tmp_path_factory):
    work = tmp_path_factory.mktemp("campaign")
    shutil.copytree(os.path.join(REPO, ".test", "config"), work / "config")
    r = snakemake(work, "-c2", "-q")
    assert r.returncode == 0, r.stderr[-3000:]
    return work


def test_tiny_campaign_produces_every_table_and_figure(tiny_campaign):
    res = tiny_campaign / "results"
    table = pd.read_csv(res / "tables" / "dissipation.csv")
    assert len(table) == 4 and set(table["liquid"]) == {"water", "glycerin"}
    assert (table["status"] == "complete").all()
    assert table["P_diss_W"].gt(0).all() and table["P_input_W"].gt(0).all()
    assert table["closure_error"].lt(0.02).all()
    assert table["wall_seconds"].gt(0).all()
    # Re by the stated definition: glycerin about 1000x below water
    re = dict(zip(table["liquid"], table["Re"]))
    assert re["water"] / re["glycerin"] == pytest.approx(1.2e-3 / 1.02e-6, rel=1e-9)
    assert (res / "tables" / "dissipation.md").read_text().count("| water_N") == 2
    assert "one realization per case" in (res / "tables" / "dissipation.md").read_text()
    cases = pd.read_csv(res / "tables" / "cases.csv")
    assert list(cases["liquid"]) == ["water", "glycerin"]
    for fig in ("energy_histories", "force_histories", "force_orbits", "energy_budget",
                "pdiss_vs_re"):
        assert (res / "figures" / f"{fig}.png").stat().st_size > 10_000, fig
    # free-surface views at the instants the 3-period runs reach (1.5 and 2.5 T; 10.5 T is not)
    views = sorted(p.name for p in (res / "figures" / "surface").iterdir())
    assert views == sorted(f"{l}_N{n}_t{t}.png" for l in ("water", "glycerin") for n in (4, 5)
                           for t in (1.5, 2.5))
    # the Fig. 3 layout: one figure, every liquid at the finest N (not-reached panels marked)
    assert (res / "figures" / "free_surface.png").stat().st_size > 10_000
    # the stage and orbit columns, pooled and per realization
    for col in ("t_I_T", "t_II_T", "t_III_T", "t_IV_T", "stages_reached", "orbit_height",
                "swirl_growth_per_T", "orbit_senses_agree"):
        assert col in table, col
    assert table["stages_reached"].str.endswith("of 1").all()
    real = pd.read_csv(res / "tables" / "realizations.csv")
    for col in ("W_NF_I_J", "dE_M_IV_J", "orbit_lean_deg", "orbit_sense_area", "orbit_phase_deg"):
        assert col in real, col
    assert real["orbit_height"].ge(0).all()
    # a probe of the config is a column: the gauge at (0, W/2) is the wall elevation eta_x0 + H
    assert table["probe_gauge_x0_max"].gt(0.15).all() and table["probe_gauge_x0_amp"].gt(0).all()
    from solver.runtime.output import read_probes, read_timeseries
    run = res / "runs" / "water_N5.h5"
    gauge, ts = read_probes(run)["gauge_x0"], read_timeseries(run)
    row = real[real["case"] == "water_N5"].iloc[0]
    assert row["probe_gauge_x0_max"] == pytest.approx(ts["eta_x0"].max() + 0.15, abs=1e-12)
    assert row["probe_gauge_x0_max"] == pytest.approx(gauge.max())
    for name, ext in (("benchmarks", "tsv"), ("logs", "log"), ("summaries", "json")):
        assert len(list((res / name).glob(f"*.{ext}"))) == 4
    # every other step logs too, in <results>/logs/<rule>/
    for rule, n in (("case_file", 4), ("summarise", 4), ("surface_views", 4), ("tables", 1),
                    ("figures", 1), ("surface_panels", 1)):
        assert len(list((res / "logs" / rule).glob("*.log"))) == n, rule


def test_report_builds(tiny_campaign):
    r = snakemake(tiny_campaign, "--report", "report.html")
    assert r.returncode == 0, r.stderr[-3000:]
    assert (tiny_campaign / "report.html").stat().st_size > 50_000


def _jobs(out):
    counts = {}
    lines = out.splitlines()
    for i, line in enumerate(lines):
        if line.startswith("job ") and "count" in line:
            for row in lines[i + 2:]:
                parts = row.split()
                if len(parts) != 2:
                    break
                counts[parts[0]] = int(parts[1])
            break
    return counts


@pytest.mark.parametrize("configfile, n_runs", [(None, 24), ("config/paper.yaml", 12)])
def test_dry_run_lists_the_expected_jobs(tmp_path, configfile, n_runs):
    shutil.copytree(os.path.join(REPO, "config"), tmp_path / "config")
    r = snakemake(tmp_path, "-n", "-c2", *(["--configfile", configfile] if configfile else []))
    assert r.returncode == 0, r.stderr[-3000:]
    jobs = _jobs(r.stdout + r.stderr)
    assert jobs["run_case"] == n_runs and jobs["summarise"] == n_runs
    assert jobs["tables"] == 1 and jobs["figures"] == 1


def test_slurm_profile_parses(tmp_path):
    shutil.copytree(os.path.join(REPO, "config"), tmp_path / "config")
    r = snakemake(tmp_path, "-n", "--profile", os.path.join(REPO, "profiles", "slurm"),
                  "--configfile", "config/paper.yaml")
    assert r.returncode == 0, r.stderr[-3000:]
    assert _jobs(r.stdout + r.stderr)["run_case"] == 12


@pytest.mark.parametrize("line, key", [
    ("liquids: [water, honey]", "liquids"),
    ("resolutions: [-3]", "resolutions"),
    ("liquids: []", "liquids"),
])
def test_invalid_config_fails_before_any_job(tmp_path, line, key):
    shutil.copytree(os.path.join(REPO, ".test", "config"), tmp_path / "config")
    cfg = tmp_path / "config" / "config.yaml"
    base = cfg.read_text()
    k = line.split(":")[0]
    text = "\n".join(l for l in base.splitlines() if not l.startswith(k + ":")) + "\n" + line + "\n"
    cfg.write_text(text)
    r = snakemake(tmp_path, "-c1")
    assert r.returncode != 0
    assert key in r.stderr
    assert not (tmp_path / "results").exists()


def test_a_failed_case_does_not_stop_the_campaign_and_is_marked(tmp_path):
    shutil.copytree(os.path.join(REPO, ".test", "config"), tmp_path / "config")
    cfg = tmp_path / "config" / "config.yaml"
    text = cfg.read_text().replace("resolutions: [4, 5]", "resolutions: [4]")
    # glycerin with an absurdly low sound speed: density leaves the sane band at once (exit 3)
    text = text.replace("\nmodel: {settling_time: 0}\n",
                        "\nmodel: {settling_time: 0}\nmodel_per_liquid: {glycerin: {sound_speed: 0.3}}\n", 1)
    cfg.write_text(text)
    r = snakemake(tmp_path, "-c2", "-q")
    assert r.returncode == 0, r.stderr[-3000:]
    table = pd.read_csv(tmp_path / "results" / "tables" / "dissipation.csv")
    st = dict(zip(table["liquid"], table["status"]))
    assert st == {"water": "complete", "glycerin": "failed"}
    note = table.set_index("liquid").loc["glycerin", "note"]
    assert "density" in note
    md = (tmp_path / "results" / "tables" / "dissipation.md").read_text()
    assert "Not complete: glycerin N = 4: failed" in md
    assert (tmp_path / "results" / "figures" / "force_orbits.png").exists()


def test_tiny_study_end_to_end(tiny_campaign):
    r = snakemake(tiny_campaign, "study", "-c2", "-q")
    assert r.returncode == 0, r.stderr[-3000:]
    st = tiny_campaign / "results" / "study"
    trade = pd.read_csv(st / "tradeoff.csv")
    assert set(trade["name"]) == {"N3", "N4", "N5", "c0_x0.7", "shifting_off"}
    assert (trade["reference"] == "N5").all()
    ref = trade.set_index("name").loc["N5"]
    assert ref["err_P_diss_W"] == 0.0 and ref["speedup_vs_reference"] == pytest.approx(1.0)
    assert trade["wall_seconds"].gt(0).all() and trade["max_rss_MB"].gt(0).all()
    # a cheaper configuration does less work than the reference (particles x steps); the speed-up
    # column is the wall times' ratio (a wall time is the machine's, under whatever load it has:
    # not asserted in a unit test)
    t = trade.set_index("name")
    assert t.loc["N3", "speedup_vs_reference"] == pytest.approx(
        t.loc["N5", "wall_seconds"] / t.loc["N3", "wall_seconds"])
    assert 3 * t.loc["N3", "n_fluid"] * t.loc["N3", "steps"] < t.loc["N5", "n_fluid"] * t.loc["N5", "steps"]
    assert (st / "pareto.png").stat().st_size > 10_000
    stab = pd.read_csv(st / "stability.csv")
    assert set(stab["name"]) == {"c0_x0.2", "cfl_1.0"}
    md = (st / "summary.md").read_text()
    assert "Convergence with resolution" in md and "Stability map" in md


def test_interrupted_campaign_resumes_its_cases(tmp_path):
    """SIGTERM to Snakemake mid-run, then the same command again: the case resumes from its
    checkpoint instead of starting over."""
    import signal
    import time

    shutil.copytree(os.path.join(REPO, ".test", "config"), tmp_path / "config")
    cfg = tmp_path / "config" / "config.yaml"
    text = cfg.read_text().replace("liquids: [water, glycerin]", "liquids: [water]")
    text = text.replace("resolutions: [4, 5]", "resolutions: [5]")
    text = text.replace("duration_periods: 3", "duration_periods: 8")
    assert "  sample_every_periods: 0.05\n" in text
    text = text.replace("  sample_every_periods: 0.05\n",
                        "  sample_every_periods: 0.05\n  checkpoint_every_seconds: 0.5\n")
    cfg.write_text(text)
    env = dict(os.environ, OMP_WAIT_POLICY="passive")
    cmd = [sys.executable, "-m", "snakemake", "--snakefile", SNAKEFILE, "--directory",
           str(tmp_path), "-c1", "--rerun-incomplete"]
    p = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env,
                         start_new_session=True)
    ckpt = tmp_path / "results" / "runs" / "water_N5.h5.ckpt"
    t0 = time.time()
    while not ckpt.exists():
        assert time.time() - t0 < 300, "no checkpoint appeared"
        assert p.poll() is None, "the campaign ended before it could be interrupted"
        time.sleep(0.1)
    time.sleep(1.0)
    os.killpg(p.pid, signal.SIGTERM)
    p.wait(timeout=60)
    assert not (tmp_path / "results" / "runs" / "water_N5.h5").exists()
    assert ckpt.exists()
    r = subprocess.run(cmd + ["-q"], capture_output=True, text=True, timeout=600, env=env)
    assert r.returncode == 0, r.stderr[-3000:]
    log = (tmp_path / "results" / "logs" / "water_N5.log").read_text()
    assert "resuming from the checkpoint" in log
    table = pd.read_csv(tmp_path / "results" / "tables" / "dissipation.csv")
    assert table["status"].tolist() == ["complete"] and table["t_end_T"].iloc[0] == pytest.approx(8)


def test_tiny_ensemble_and_sweep_end_to_end(tmp_path):
    """K = 2 realizations of a 2 x 2 forcing sweep (one liquid, one N) through Snakemake: one
    row per run in realizations.csv, one per case in dissipation.csv with the pooled statistics,
    regimes.csv and the regime map; the two realizations of a case differ only in their seed."""
    shutil.copytree(os.path.join(REPO, ".test", "config"), tmp_path / "config")
    cfg = tmp_path / "config" / "config.yaml"
    text = cfg.read_text().replace("liquids: [water, glycerin]", "liquids: [water]")
    text = text.replace("resolutions: [4, 5]", "resolutions: [4]")
    text += ("realizations: 2\n"
             "sweep: {frequency_ratios: [0.9, 1.0], amplitude_ratios: [0.005, 0.01]}\n")
    cfg.write_text(text)
    r = snakemake(tmp_path, "-c2", "-q")
    assert r.returncode == 0, r.stderr[-3000:]
    res = tmp_path / "results"
    runs = pd.read_csv(res / "tables" / "realizations.csv")
    assert len(runs) == 8 and sorted(set(runs["realization"])) == [0, 1]
    assert (res / "runs" / "water_N4_f0.9_a0.005_r1.h5").exists()
    table = pd.read_csv(res / "tables" / "dissipation.csv")
    assert len(table) == 4 and (table["n_realizations"] == 2).all()
    for _, row in table.iterrows():
        mine = runs[runs["case"] == row["case"]]["P_diss_W"]
        assert row["P_diss_W"] == pytest.approx(mine.mean())
        assert row["P_diss_std_W"] == pytest.approx(mine.std(ddof=1))
        assert row["P_diss_ci95_W"] == pytest.approx(12.706 * mine.std(ddof=1) / 2 ** 0.5)
    # the realizations differ (a seed of 1e-3 relative is enough for a nonzero difference)
    assert (table["P_diss_std_W"] > 0).all()
    regimes = pd.read_csv(res / "tables" / "regimes.csv")
    assert sorted(zip(regimes["frequency_ratio"], regimes["amplitude_ratio"])) == \
        [(0.9, 0.005), (0.9, 0.01), (1.0, 0.005), (1.0, 0.01)]
    assert set(regimes["regime"]) <= {"planar", "swirling", "irregular", "mixed", "undetermined"}
    assert (res / "figures" / "regime_map.png").stat().st_size > 10_000
    assert (res / "figures" / "frequency_response.png").stat().st_size > 10_000
    md = (res / "tables" / "dissipation.md").read_text()
    assert "Each number rests on 2 realizations per case" in md
    # the figures show one realization and say which
    assert (res / "figures" / "surface" / "water_N4_f0.9_a0.005_r0_t1.5.png").exists()


def test_regimes_target_runs_its_own_matrix(tmp_path):
    shutil.copytree(os.path.join(REPO, ".test", "config"), tmp_path / "config")
    cfg = tmp_path / "config" / "config.yaml"
    cfg.write_text(cfg.read_text() + (
        "regimes:\n  liquids: [water]\n  resolutions: [4]\n  duration_periods: 3\n"
        "  analysis: {window_periods: 1.5}\n"
        "  sweep: {frequency_ratios: [0.8, 1.0], amplitude_ratios: [0.01]}\n"))
    r = snakemake(tmp_path, "regimes", "-c2", "-q")
    assert r.returncode == 0, r.stderr[-3000:]
    res = tmp_path / "results" / "regimes"
    regimes = pd.read_csv(res / "tables" / "regimes.csv")
    assert list(regimes["frequency_ratio"]) == [0.8, 1.0]
    assert (res / "figures" / "regime_map.png").exists()
    assert (res / "figures" / "frequency_response.png").exists()
    assert not (tmp_path / "results" / "tables").exists()  # the campaign itself did not run


def test_settings_and_convergence_targets_run_their_own_matrices(tmp_path):
    """snakemake settings (model variants x K) and snakemake convergence (N series with its own
    realizations per N) end to end on the tiny config."""
    shutil.copytree(os.path.join(REPO, ".test", "config"), tmp_path / "config")
    cfg = tmp_path / "config" / "config.yaml"
    cfg.write_text(cfg.read_text() + (
        "settings:\n  liquids: [water]\n  resolutions: [4]\n  realizations: 2\n"
        "  variants: {default: {}, c0_x0.7: {sound_speed_factor: 0.7}}\n"
        "convergence_config: config/convergence.yaml\n"))
    (tmp_path / "config" / "convergence.yaml").write_text(
        "liquids: [water]\nresolutions: [3, 4, 5]\nrealizations: 1\n"
        "realizations_per_resolution: {5: 2}\n")
    r = snakemake(tmp_path, "settings", "convergence", "-c2", "-q")
    assert r.returncode == 0, r.stderr[-3000:]
    res = tmp_path / "results"
    st = pd.read_csv(res / "settings" / "tables" / "settings.csv")
    assert sorted(st["variant"]) == ["c0_x0.7", "default"] and (st["K"] == 2).all()
    assert st.set_index("variant").loc["default", "change_vs_default"] == 0
    assert "Closest to the paper" in (res / "settings" / "tables" / "settings.md").read_text()
    conv = pd.read_csv(res / "convergence" / "convergence.csv")
    assert list(conv["N"]) == [3, 4, 5] and list(conv["K"]) == [1, 1, 2]
    assert conv["P_diss_W"].gt(0).all() and (conv["status"] == "complete").all()
    # three complete N: the observed order column is filled in (a number, or nan when the three
    # values are not monotonic) and the summary names the finest N
    assert conv["observed_order"].nunique(dropna=False) == 1
    assert "finest complete N = 5" in (res / "convergence" / "convergence.md").read_text()
    assert (res / "convergence" / "figures" / "convergence.png").stat().st_size > 10_000
    assert not (res / "tables").exists()  # the campaign itself did not run


def test_a_section_s_threads_per_run_reaches_its_solver_jobs(tmp_path):
    """threads_per_run in the convergence file gives its runs that many threads (the job's
    threads and the solver's --threads); the campaign's runs keep the campaign's."""
    shutil.copytree(os.path.join(REPO, ".test", "config"), tmp_path / "config")
    cfg = tmp_path / "config" / "config.yaml"
    cfg.write_text(cfg.read_text() + "convergence_config: config/convergence.yaml\n")
    (tmp_path / "config" / "convergence.yaml").write_text(
        "liquids: [water]\nresolutions: [4]\nrealizations: 1\nthreads_per_run: 2\n")
    r = snakemake(tmp_path, "convergence", "all", "-n", "-p", "-c2")
    assert r.returncode == 0, r.stderr[-3000:]
    out = r.stdout + r.stderr
    conv = [l for l in out.splitlines() if " run results/convergence/cases/" in l]
    camp = [l for l in out.splitlines() if " run results/cases/" in l]
    assert conv and all("--threads 2" in l for l in conv)
    assert camp and all("--threads 1" in l for l in camp)


def test_snakemake_killed_9_orphan_and_rerun_never_corrupt_the_run(tmp_path):
    """kill -9 of Snakemake leaves its solver job running (an orphan) and its directory lock.
    The same command then refuses until `snakemake --unlock` (docs/campaign.md says so); rerun
    while the orphan runs, the job is refused at once by the solver's output lock (naming the
    orphan), and the orphan completes a readable file; the next rerun completes the campaign."""
    import signal
    import time

    import h5py

    shutil.copytree(os.path.join(REPO, ".test", "config"), tmp_path / "config")
    cfg = tmp_path / "config" / "config.yaml"
    text = cfg.read_text().replace("liquids: [water, glycerin]", "liquids: [water]")
    text = text.replace("resolutions: [4, 5]", "resolutions: [5]")
    text = text.replace("duration_periods: 3", "duration_periods: 6")
    cfg.write_text(text)
    env = dict(os.environ, OMP_WAIT_POLICY="passive")
    cmd = [sys.executable, "-m", "snakemake", "--snakefile", SNAKEFILE, "--directory",
           str(tmp_path), "-c1"]
    p = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
    run = tmp_path / "results" / "runs" / "water_N5.h5"
    partial = str(run) + ".partial"
    t0 = time.time()
    while not os.path.exists(partial):
        assert time.time() - t0 < 300 and p.poll() is None, "the run never started"
        time.sleep(0.1)
    p.send_signal(signal.SIGKILL)  # Snakemake alone: its solver job goes on
    p.wait(timeout=30)
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=300, env=env)
    assert r.returncode != 0 and "--unlock" in r.stderr
    assert subprocess.run(cmd + ["--unlock"], capture_output=True, timeout=300,
                          env=env).returncode == 0
    orphan_running = os.path.exists(str(run) + ".lock") and not run.exists()
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=600, env=env)
    log = (tmp_path / "results" / "logs" / "water_N5.log").read_bytes().decode(errors="replace")
    if orphan_running and r.returncode != 0:
        assert "another run is writing it" in log  # the clear refusal
    t0 = time.time()
    while os.path.exists(str(run) + ".lock"):  # the orphan finishes
        assert time.time() - t0 < 300
        time.sleep(0.2)
    r = subprocess.run(cmd + ["-q"], capture_output=True, text=True, timeout=600, env=env)
    assert r.returncode == 0, r.stderr[-3000:]
    with h5py.File(run, "r") as f:  # complete and readable
        assert f.attrs["status"] == "complete" and len(f["timeseries/t"]) > 100
    table = pd.read_csv(tmp_path / "results" / "tables" / "dissipation.csv")
    assert table["status"].tolist() == ["complete"]


# -- a campaign shorter than its figures' instants; dry runs and damaged run files ----------------
def _short_config(work):
    """One liquid, N = 4, 2.5 periods, one realization, and the schema's default surface instants
    (the seed paper's 10.5 ... 63.25 T): every instant of its figures lies beyond the run's end."""
    shutil.copytree(os.path.join(REPO, ".test", "config"), work / "config")
    cfg = work / "config" / "config.yaml"
    text = cfg.read_text()
    for old, new in (("liquids: [water, glycerin]", "liquids: [water]"),
                     ("resolutions: [4, 5]", "resolutions: [4]"),
                     ("duration_periods: 3", "duration_periods: 2.5"),
                     (", surface_instants: [1.5, 2.5, 10.5]", "")):
        assert old in text, old
        text = text.replace(old, new)
    cfg.write_text(text)


@pytest.fixture(scope="module")
def short_campaign(tmp_path_factory):
    work = tmp_path_factory.mktemp("short_campaign")
    _short_config(work)
    r = snakemake(work, "--cores", "1", "-q")
    assert r.returncode == 0, r.stderr[-3000:]
    return work, r.stderr


def test_a_campaign_shorter_than_its_figures_instants_runs_to_the_end(short_campaign):
    """It used to stop in surface_panels ('cannot write empty image'): the
    instants not reached are panels that say where the run ends, and a line says they get no
    surface views."""
    work, err = short_campaign
    res = work / "results"
    table = pd.read_csv(res / "tables" / "dissipation.csv")
    assert table["status"].tolist() == ["complete"] and table["P_diss_W"].gt(0).all()
    for fig in ("energy_histories", "force_histories", "force_orbits", "energy_budget",
                "pdiss_vs_re", "free_surface"):
        assert (res / "figures" / f"{fig}.png").stat().st_size > 5_000, fig
    assert not (res / "figures" / "surface").exists()  # no instant within the run: no views
    assert "analysis.surface_instants 10.5, 20.5, 53.75, 58, 63.25 T lie beyond duration_periods = 2.5" in err
    log = (res / "logs" / "surface_panels" / "surface_panels.log").read_text()
    assert log.count("not reached: the run ends at 2.5 T") == 5, log


def test_figures_degrade_on_runs_that_end_early(short_campaign, tmp_path):
    """The figures of runs cut short (inside the forcing ramp, before the analysis window), of no
    run at all and of no instant say so instead of failing."""
    from solver.post import plots
    from solver.post.runs import read_run

    work, _ = short_campaign
    path = work / "results" / "runs" / "water_N4.h5"
    s, _, case = read_run(str(path))
    tt = s["t"] / case["period"]
    assert plots.run_end(str(path)) == (pytest.approx(2.5), "complete")
    assert plots.not_reached_note(10.5, 2.5, "complete") == "not reached: the run ends at 2.5 T"
    assert plots.not_reached_note(10.5, 1.2, "failed") == "not reached: the run fails at 1.2 T"
    for cut, window, note in ((0.3, 0.0, "within the forcing ramp"), (1.2, 0.7, "not 1.5 T"),
                              (2.5, 1.5, "")):
        m = tt <= cut + 1e-9
        w, why = plots.orbit_window(tt[m], case, 1.5)
        assert w == pytest.approx(window) and note in why, (cut, w, why)
        runs = {("water", 4): ({k: v[m] for k, v in s.items()}, case)}
        for fig in (plots.energy_histories, plots.force_histories, plots.energy_budget):
            fig(runs, tmp_path / f"{fig.__name__}_{cut}.png")
        plots.force_orbits(runs, tmp_path / f"orbits_{cut}.png", window_periods=1.5)
    for fig in (plots.energy_histories, plots.force_histories, plots.force_orbits,
                plots.energy_budget):
        fig({}, tmp_path / f"{fig.__name__}_none.png")  # every run failed before its first sample
        assert (tmp_path / f"{fig.__name__}_none.png").stat().st_size > 1000
    plots.free_surface_panels({}, [], ["water"], tmp_path / "no_instant.png")
    plots.free_surface_panels({}, [10.5], ["water"], tmp_path / "not_reached.png",
                              {(10.5, "water"): "not reached: the run ends at 2.5 T"})
    assert (tmp_path / "no_instant.png").exists() and (tmp_path / "not_reached.png").exists()


def _tree(root):
    """{path: (size, mtime_ns)} of every file and folder under root, Snakemake's own .snakemake
    folder aside (a dry run refreshes Snakemake's IO cache there)."""
    out = {}
    for dirpath, dirs, files in os.walk(root):
        dirs[:] = [d for d in dirs if not (dirpath == str(root) and d == ".snakemake")]
        for name in dirs + files:
            p = os.path.join(dirpath, name)
            st = os.lstat(p)
            out[os.path.relpath(p, root)] = (st.st_size, st.st_mtime_ns)
    return out


def test_a_dry_run_changes_nothing_and_a_damaged_run_file_is_redone(short_campaign, tmp_path):
    """`snakemake -n` with a truncated run file lists its run (forced) and
    everything after it, and leaves every file as it was; the real run then moves the file to
    .damaged, redoes the run, and the next dry run has nothing to do."""
    import h5py

    work = tmp_path / "campaign"
    shutil.copytree(short_campaign[0], work)  # (copy2: the mtimes are kept)
    run = work / "results" / "runs" / "water_N4.h5"
    size = run.stat().st_size
    with open(run, "r+b") as fh:
        fh.truncate(size // 3)
    before = _tree(work)
    r = snakemake(work, "-n", "--cores", "1")
    assert r.returncode == 0, r.stderr[-3000:]
    out = r.stdout + r.stderr
    assert "run file results/runs/water_N4.h5 cannot be read" in out
    assert "a dry run changes nothing" in out
    jobs = _jobs(out)
    assert jobs["run_case"] == 1 and jobs["summarise"] == 1 and jobs["tables"] == 1
    assert _tree(work) == before  # names, sizes and mtimes: nothing renamed, nothing written
    r = snakemake(work, "--cores", "1", "-q")
    assert r.returncode == 0, r.stderr[-3000:]
    assert "moved to results/runs/water_N4.h5.damaged, the run is redone" in r.stderr
    assert (work / "results" / "runs" / "water_N4.h5.damaged").stat().st_size == size // 3
    assert (work / "results" / "runs" / "water_N4.xdmf.damaged").exists()
    with h5py.File(run, "r") as f:
        assert f.attrs["status"] == "complete" and len(f["timeseries/t"]) > 40
    assert pd.read_csv(work / "results" / "tables" / "dissipation.csv")["status"].tolist() == \
        ["complete"]
    r = snakemake(work, "-n", "--cores", "1")
    assert r.returncode == 0 and "Nothing to be done" in r.stdout + r.stderr, r.stderr[-3000:]


PARSE_ONLY = r'''
import collections, json, sys
from pathlib import Path
import solver.case, solver.post.matrix as matrix
calls = collections.Counter()
def counting(resolve):
    def wrapped(raw, *a, **k):
        calls[raw.get("name")] += 1
        return resolve(raw, *a, **k)
    return wrapped
matrix.resolve = counting(matrix.resolve)
solver.case.resolve = counting(solver.case.resolve)
from snakemake.api import SnakemakeApi
from snakemake.settings.types import (ConfigSettings, DeploymentSettings, OutputSettings,
                                      ResourceSettings, StorageSettings, WorkflowSettings)
with SnakemakeApi(OutputSettings(quiet=None)) as api:
    wf = api.workflow(resource_settings=ResourceSettings(cores=1), config_settings=ConfigSettings(),
                      storage_settings=StorageSettings(), workflow_settings=WorkflowSettings(),
                      deployment_settings=DeploymentSettings(), snakefile=Path(sys.argv[1]),
                      workdir=Path(sys.argv[2]))._workflow  # parses the Snakefile, no DAG
    plan = wf.globals["PLAN"]  # the Snakefile's one plan (solver.campaign.build_plan)
    runs = [r for _cfg, rr in plan.matrices.values() for r in rr]
    print("PARSED " + json.dumps({"config": wf.config, "calls": {r: calls[r] for r in runs},
                                  "snapshot_periods": plan.config["output"].get("snapshot_periods")}))
'''


def test_parsing_resolves_each_case_once_and_leaves_config_as_read(tmp_path):
    """The Snakefile's plan works on a copy of `config` (the schema's defaults and the
    snapshot instants go into the copy) and resolves each case of the matrix once. (Parses the
    workflow through Snakemake's API: Snakemake's `config` is not visible from outside.)"""
    import json

    import yaml

    shutil.copytree(os.path.join(REPO, ".test", "config"), tmp_path / "config")
    (tmp_path / "parse.py").write_text(PARSE_ONLY)
    r = subprocess.run([sys.executable, str(tmp_path / "parse.py"), SNAKEFILE, str(tmp_path)],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-3000:]
    (line,) = [ln for ln in r.stdout.splitlines() if ln.startswith("PARSED ")]
    parsed = json.loads(line[len("PARSED "):])
    as_read = yaml.safe_load((tmp_path / "config" / "config.yaml").read_text())
    assert parsed["config"] == as_read  # no defaults filled in, no snapshot_periods added
    assert parsed["snapshot_periods"] == [1.5, 2.5]  # ... they are in the plan's copy
    # every run of the campaign and of its sections (here the repository's convergence file)
    calls = parsed["calls"]
    assert {f"{l}_N{n}" for l in ("water", "glycerin") for n in (4, 5)} <= set(calls)
    assert set(calls.values()) == {1}, calls


def test_a_cascade_refines_the_coarse_run_and_the_tables_mark_it(tmp_path):
    """Campaign key refine: the coarse run at N = 4 (with a snapshot at the switch) and
    the N = 6 run refined from it at 1.5 T; the refined run's file names its parent, the tables
    keep it as a row of its own, marked with the N it came from and the wall time of its path."""
    shutil.copytree(os.path.join(REPO, ".test", "config"), tmp_path / "config")
    cfg = tmp_path / "config" / "config.yaml"
    text = cfg.read_text()
    for old, new in (("liquids: [water, glycerin]", "liquids: [water]"),
                     ("resolutions: [4, 5]", "resolutions: [6]\nrefine: {water: {from: 4, at_periods: 1.5}}"),
                     ("duration_periods: 3", "duration_periods: 2.5"),
                     ("window_periods: 1.5", "window_periods: 0.5")):
        assert old in text, old
        text = text.replace(old, new)
    cfg.write_text(text)
    r = snakemake(tmp_path, "-n")
    assert r.returncode == 0, r.stderr[-3000:]
    r = snakemake(tmp_path, "--cores", "1", "-q")
    assert r.returncode == 0, r.stderr[-3000:]
    import h5py
    res = tmp_path / "results"
    with h5py.File(res / "runs" / "water_N6_rf4.h5", "r") as f:
        assert f.attrs["status"] == "complete" and f.attrs["parent_resolution"] == 4
        assert os.path.samefile(f.attrs["parent_path"], res / "runs" / "water_N4.h5")
    with h5py.File(res / "runs" / "water_N4.h5", "r") as f:  # the switch is one of its snapshots
        period = float(__import__("yaml").safe_load(f.attrs["case_yaml"])["period"])
        assert any(abs(g.attrs["t"] - 1.5 * period) < 1e-9 for g in f["snapshots"].values())
    table = pd.read_csv(res / "tables" / "dissipation.csv").set_index("case")
    assert set(table.index) == {"water_N4", "water_N6_rf4"}
    assert table.loc["water_N6_rf4", "refined_from_N"] == 4
    assert abs(table.loc["water_N6_rf4", "refined_at_T"] - 1.5) < 1e-9
    assert table.loc["water_N6_rf4", "wall_path_seconds"] > table.loc["water_N6_rf4", "wall_seconds"]
    assert pd.isna(table.loc["water_N4", "refined_from_N"])
