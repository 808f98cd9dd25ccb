"""The command line: KEY=VALUE overrides (typed as YAML, validated like YAML keys), output directories that are
never silently overwritten, --json summaries, --version, and the viewer's replay loop (headless).  The runs
have the default 6 s spec, which test_rollout.py and test_sweep.py share: one compile in the session."""

import csv
import json
import os

import numpy as np
import pytest
import yaml

from hicjax.core import config
from hicjax.core.config import ConfigError
from hicjax.core.helpers import claim_dir
from hicjax import cli, view


def test_overrides_are_typed_as_yaml_and_validated_like_yaml_keys():
    over = config.parse_overrides(["controller.K2g=80", "modes.switching=hard", "controller.tau_d=false",
                                   "controller.K1g=[1500,1500,1500,100,100,100]", "scenario.known_at=[0.3, 0.4]"])
    assert over == {"controller.K2g": 80, "modes.switching": "hard", "controller.tau_d": False,
                    "controller.K1g": [1500, 1500, 1500, 100, 100, 100], "scenario.known_at": [0.3, 0.4]}
    cfg = config.load(overrides=over)
    assert cfg.controller.K2g == 80.0 and isinstance(cfg.controller.K2g, float) and cfg.modes.switching == "hard"
    assert cfg.controller.tau_d is False and cfg.controller.K1g[3] == 100.0
    path, over = cli._split_config(["configs/experiment1.yaml", "run.seed=4"])
    assert path == "configs/experiment1.yaml" and over == {"run.seed": 4}
    assert cli._split_config(["run.seed=4"]) == (None, {"run.seed": 4})
    with pytest.raises(ConfigError, match="did you mean controller.K2g"):
        config.load(overrides=config.parse_overrides(["controller.K2=3"]))
    with pytest.raises(ConfigError, match="expected a number"):
        config.load(overrides=config.parse_overrides(["factors.f_0=high"]))
    with pytest.raises(ConfigError, match=r"write 1.0e\+5"):
        config.load(overrides=config.parse_overrides(["controller.K2g=1.0e5"]))
    with pytest.raises(ConfigError, match="is not one of"):
        config.load(overrides=config.parse_overrides(["modes.switching=soft"]))
    with pytest.raises(ConfigError, match="expected an override KEY=VALUE"):
        config.parse_overrides(["controller.K2g"])
    with pytest.raises(ConfigError, match="not valid YAML"):
        config.parse_overrides(["controller.K1g=[1, 2"])


def test_a_bad_override_stops_every_command_before_it_computes(capsys):
    assert cli.main(["run", "controller.K2=3"]) == 2
    assert "did you mean controller.K2g" in capsys.readouterr().err
    assert cli.main(["sweep", "sweeps/quick.yaml", "factors.p=six"]) == 2
    assert "factors.p: expected a number" in capsys.readouterr().err
    assert cli.main(["tune", "sweeps/tune.yaml", "tank.T_min=-1"]) == 2
    assert "tank.T_min: must be > 0" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        cli.main(["bench", "controller.K2="])
    assert "controller.K2g" in capsys.readouterr().err


def test_impossible_sizes_and_bad_files_are_refused_with_what_to_do(tmp_path, capsys):
    """Batch sizes below 1, a duration whose record no host holds, a latency of a whole camera period, a report
    input that is no bench file, a frame rate or FD step of 0 or below: each an error that names the value or the
    file, before any compile."""
    for bad in ("0", "-1"):
        with pytest.raises(SystemExit) as e:
            cli.main(["bench", "--batch", bad])
        assert e.value.code == 2 and "must be at least 1" in capsys.readouterr().err
    assert cli.main(["run", "scenario.duration=1.0e+12", "--out", str(tmp_path / "long")]) == 2
    assert "raise run.stride" in capsys.readouterr().err
    assert cli.main(["run", "sensing.camera_latency=0.0333", "--out", str(tmp_path / "late")]) == 2
    assert "not below the camera's period of 33 cycles" in capsys.readouterr().err
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    assert cli.main(["report", str(bad), "--out", str(tmp_path / "rep")]) == 2
    assert f"{bad}: not a bench JSON file" in capsys.readouterr().err
    # a frame rate or a difference step that is no positive number: argparse's one line, nothing written
    for argv in (["render", str(tmp_path), "--fps", "0"], ["render", str(tmp_path), "--fps", "-5"],
                 ["gradcheck", "sweeps/tune_cpu.yaml", "--diagnose", "--h", "0", "--out", str(tmp_path / "gc")]):
        with pytest.raises(SystemExit) as e:
            cli.main(argv)
        assert e.value.code == 2 and "must be a finite number > 0" in capsys.readouterr().err, argv
    assert not (tmp_path / "gc").exists()
    # a parameter the spec does not tune, named to the diagnosis: one line, before any compile
    assert cli.main(["gradcheck", "sweeps/tune_cpu.yaml", "--diagnose", "--params", "factors.nope",
                     "--out", str(tmp_path / "gc")]) == 2
    assert "--params: ['factors.nope'] are not parameters" in capsys.readouterr().err
    assert not (tmp_path / "gc").exists()
    # a contest with one seed, a budget ratio of 0, a start outside its box: one line, before any compile
    spec = yaml.safe_load(open("sweeps/tune_mistuned.yaml"))
    for change, message in ((lambda s: s["contest"].update(seeds=1), "contest.seeds: a contest compares methods"),
                            (lambda s: s["contest"].update(gradient_share=0), "contest.gradient_share: must be > 0"),
                            (lambda s: s["params"]["factors.f_0"].update(init=40.0),
                             "params.factors.f_0: the initial value 40.0 must lie strictly inside the bounds")):
        bad_spec = yaml.safe_load(yaml.safe_dump(spec))
        change(bad_spec)
        path = tmp_path / "contest.yaml"
        path.write_text(yaml.safe_dump(bad_spec).replace("base: configs/default.yaml", f"base: {os.path.abspath('configs/default.yaml')}"))
        assert cli.main(["contest", str(path), "--out", str(tmp_path / "ct")]) == 2
        err = capsys.readouterr().err
        assert message in err and len(err.strip().splitlines()) == 1, err
    assert not (tmp_path / "ct").exists()


def test_unusable_inputs_are_refused_in_one_line_before_anything_runs(tmp_path, capsys):
    """The class of input that used to end in a traceback after work was done: an output folder below a file (every
    command that writes), a seed that JAX would fold onto a smaller one (PRNGKey keeps 32 bits: 2**32 + 5 drew seed
    5's scenarios) in a config, a sweep spec or a tuning spec, a playback speed of 0, a negative rollout index, a
    CMA-ES population of 1 (pycma refused it only after the whole gradient run), a bench file path below a file.
    Each is one line naming the value, exit status 2, nothing written."""
    blocker = tmp_path / "a_file"
    blocker.write_text("x")
    under = str(blocker / "out")
    for argv in (["run", "--out", under], ["sweep", "sweeps/quick.yaml", "--out", under],
                 ["tune", "sweeps/tune_cpu.yaml", "--out", under], ["report", str(tmp_path), "--out", under]):
        assert cli.main(argv) == 2, argv
        err = capsys.readouterr().err.strip()
        assert "is a file, so no folder can be made below it" in err and len(err.splitlines()) == 1, err
    assert sorted(os.listdir(tmp_path)) == ["a_file"]
    assert cli.main(["run", "--seed", str(2**32 + 5)]) == 2
    assert "run.seed: must lie in [0, 4294967295]" in capsys.readouterr().err
    spec = tmp_path / "seeded.yaml"
    spec.write_text(f"base: configs/default.yaml\nvariants: {{a: {{}}}}\nseed: {2**40}\n")
    assert cli.main(["sweep", str(spec)]) == 2
    assert "seed: must lie in" in capsys.readouterr().err
    tune = tmp_path / "tune.yaml"
    tune.write_text("base: configs/default.yaml\nparams: {controller.K2g: {bounds: [10.0, 200.0]}}\n"
                    "search: {population: 1}\n")
    assert cli.main(["tune", str(tune), "--out", str(tmp_path / "t")]) == 2
    assert "search.population: CMA-ES ranks at least 2" in capsys.readouterr().err
    tune.write_text(f"base: configs/default.yaml\nparams: {{controller.K2g: {{bounds: [10.0, 200.0]}}}}\nseed: {2**32 - 10}\n")
    assert cli.main(["tune", str(tune), "--out", str(tmp_path / "t")]) == 2
    assert "seed: must lie in [0, 4294966195]" in capsys.readouterr().err
    for argv, what in ((["view", str(tmp_path), "--speed", "0"], "--speed"), (["render", str(tmp_path), "--rollout", "-1"],
                                                                               "--rollout")):
        with pytest.raises(SystemExit):
            cli.main(argv)
        assert what in capsys.readouterr().err
    with pytest.raises(SystemExit):
        cli.main(["bench", "--json", str(blocker / "b.json")])
    assert "--json" in capsys.readouterr().err
    assert not (tmp_path / "t").exists()


def test_progress_shows_the_compile_then_the_rollouts_and_never_nan():
    """On a terminal: the wait is named before the first rollout ("compiling the rollout"), then the rollouts with
    their count and rate; the ETA is unknown ("?") rather than NaN while it cannot be estimated; its rate counts
    from the first rollout (the compile left out: tqdm's initial).  Not on a terminal (a log, CI): nothing."""
    import io

    from hicjax.core.helpers import Progress

    class Terminal(io.StringIO):
        def isatty(self):
            return True

    out = Terminal()
    show = Progress("hicjax run default", stream=out)
    assert "hicjax run default: compiling the rollout…" in out.getvalue()
    show(1, 10)
    assert show.bar.initial == 1, "the rate starts after the first rollout, which carried the compile"
    for k in range(2, 11):
        show(k, 10)
    text = out.getvalue()
    assert "10/10" in text and "nan" not in text.lower() and "rollout/s" in text
    quiet = io.StringIO()
    show = Progress("hicjax run default", stream=quiet)
    show(1, 2)
    show(2, 2)
    assert quiet.getvalue() == ""


def test_a_non_empty_out_is_refused_unless_forced(tmp_path, capsys):
    out = tmp_path / "old"
    out.mkdir()
    (out / "metrics.csv").write_text("the earlier run's metrics")
    (out / "notes.txt").write_text("mine")
    assert cli.main(["run", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "is not empty" in err and "--force" in err
    assert (out / "metrics.csv").read_text() == "the earlier run's metrics", "nothing was written"
    # --force removes the command's own files only
    assert claim_dir(str(out), force=True, outputs=("metrics.csv",)) is False
    assert not (out / "metrics.csv").exists() and (out / "notes.txt").read_text() == "mine"
    # a sweep or tuning directory of the same spec is resumed, of another spec refused
    (out / "spec.yaml").write_text(yaml.safe_dump({"digest": "abc"}))
    assert claim_dir(str(out), force=False, digest_="abc") is True
    with pytest.raises(FileExistsError, match="not this command's own directory"):
        claim_dir(str(out), force=False, digest_="xyz")
    assert claim_dir(str(tmp_path / "new"), force=False) is False and (tmp_path / "new").is_dir()


def test_run_with_overrides_prints_json_and_records_them(tmp_path, capsys):
    out = str(tmp_path / "run")
    assert cli.main(["run", "controller.K2g=80", "run.rollouts=1", "scenario.duration=6", "--seed", "5", "--out", out,
                     "--json"]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert printed["run_directory"] == out and printed["rollouts"] == 1 and printed["failed"] == 0
    row = [r for r in csv.DictReader(open(os.path.join(out, "metrics.csv")))][0]
    assert printed["scan_force_mean"]["mean"] == pytest.approx(float(row["scan_force_mean"]), rel=1e-6)
    assert abs(printed["scan_force_mean"]["mean"] - 10.0) < 2.0, "the scan presses at its 10 N target"
    text = open(os.path.join(out, "config.yaml")).read()
    assert text.startswith("# hicjax run (embedded default) controller.K2g=80 run.rollouts=1 scenario.duration=6 "
                           "run.seed=5")
    resolved = yaml.safe_load(text)
    assert resolved["controller"]["K2g"] == 80.0 and resolved["run"]["seed"] == 5
    assert cli.main(["run", "run.rollouts=1", "--out", out]) == 2, "the finished run is not written over"


def test_sweep_prints_json(tmp_path, capsys):
    spec = tmp_path / "s.yaml"
    spec.write_text(yaml.safe_dump({"axes": {"factors.f_0": [10.0, 14.0]}, "rollouts": 1}))
    out = str(tmp_path / "sweep")
    assert cli.main(["sweep", str(spec), "scenario.push.prob=0.0", "scenario.duration=6", "--out", out, "--json"]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert printed["sweep_directory"] == out and printed["points"] == 2 and printed["items"] == 2
    with open(os.path.join(out, "spec.yaml")) as fh:
        assert yaml.safe_load(fh)["base_config"]["scenario"]["push"]["prob"] == 0.0, "the override reached the base"


def test_version(capsys):
    with pytest.raises(SystemExit) as e:
        cli.main(["--version"])
    assert e.value.code == 0
    line = capsys.readouterr().out
    for what in ("hicjax 0.1.0", "jax ", "mujoco ", "mujoco-mjx ", "devices: "):
        assert what in line, line


def test_viewer_replay_paces_and_captions_every_window():
    t = np.arange(5) * 0.01
    rec = {"t": t, "mode": np.array([0, 0, 2, 2, 1]), "f_z": np.linspace(0, 10, 5),
           "qpos": np.arange(5)[:, None] * np.ones((5, 8)), "mocap_pos": np.zeros((5, 3, 3))}
    now, slept, shown = [0.0], [], []
    sleep = lambda s: (slept.append(s), now.__setitem__(0, now[0] + s))
    show = lambda qpos, mocap, text: shown.append((float(qpos[0]), text)) or True
    assert view.replay(rec, show, speed=0.5, sleep=sleep, clock=lambda: now[0], loops=2) == 10
    assert [q for q, _ in shown] == [0, 1, 2, 3, 4] * 2
    assert "recovery" in shown[2][1] and "Ef_z =  10.0 N" in shown[4][1] and "t =  0.04 s" in shown[4][1]
    assert sum(slept) == pytest.approx(2 * 0.04 / 0.5), "one pass of 0.04 s simulated takes 0.08 s at half speed"
    stop = lambda qpos, mocap, text: float(qpos[0]) < 2
    assert view.replay(rec, stop, sleep=lambda s: None, clock=lambda: 0.0) == 2, "closing the window ends it"
    shown.clear()
    faults = np.zeros((5, 5), int)
    faults[3, 2] = 4  # a lost command in window 3
    view.replay({**rec, "fault_cycles": faults}, show, sleep=lambda s: None, clock=lambda: 0.0, loops=1)
    assert "FAULT: cmd lost" in shown[3][1] and "FAULT" not in shown[2][1]


def test_view_without_a_display_points_to_render(tmp_path, monkeypatch, capsys):
    run = tmp_path / "run"
    run.mkdir()
    np.savez(run / "trajectories.npz", t=np.zeros((1, 2)), mode=np.zeros((1, 2), int), f_z=np.zeros((1, 2)),
             qpos=np.zeros((1, 2, 8)), mocap_pos=np.zeros((1, 2, 3, 3)))
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert cli.main(["view", str(run)]) == 2
    assert f"hicjax render {run} --rollout 0" in capsys.readouterr().err
