"""The generated regions of README.md, docs/results.md and docs/performance.md are what their raw files under docs/runs/ give
(hicjax report --check), and a deliberate edit of one cited number inside a region is caught."""

import os

from hicjax import regenerate

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
DOCS = [os.path.join(ROOT, "README.md"), os.path.join(ROOT, "docs", "results.md"),
        os.path.join(ROOT, "docs", "performance.md")]


def test_every_generated_region_is_what_its_raw_tables_give_and_an_edit_is_caught(tmp_path):
    assert regenerate.update(DOCS, check=True, root=ROOT) == [], (
        "a generated region is stale: hicjax report --update README.md docs/results.md docs/performance.md")
    readme = [m["spec"] for m in regenerate.REGION.finditer(open(DOCS[0]).read())]
    assert any(s.startswith("bench ") for s in readme), "README's performance table stays generated"
    specs = [m["spec"] for m in regenerate.REGION.finditer(open(DOCS[1]).read())]
    assert any(s.startswith("contest ") for s in specs) and any(s.startswith("acceptance ") for s in specs), (
        "docs/results.md's cited tables stay generated")
    # the edit on the contest's region of docs/results.md alone (regenerating the whole document twice more costs a
    # minute of CI): the region as it stands in the document, hand-written text around it
    region = next(m.group(0) for m in regenerate.REGION.finditer(open(DOCS[1]).read()) if m["spec"].startswith("contest "))
    edited = tmp_path / "results.md"
    edited.write_text("Text by hand.\n" + region + "\nMore text.\n")
    text = edited.read_text()
    cited = "| base config | 1.434 [1.25, 1.62] |"
    assert text.count(cited) == 1, "the base config's held-out objective, in the contest's region"
    edited.write_text(text.replace(cited, "| base config | 1.433 [1.25, 1.62] |"))
    (changed,) = regenerate.update([str(edited)], check=True, root=ROOT)
    assert "contest docs/runs/2026-12-21-h100/tune_gpu-evaluation.json" in changed
    assert "1.433 [1.25" in edited.read_text(), "check writes nothing"
    regenerate.update([str(edited)], root=ROOT)
    assert regenerate.update([str(edited)], check=True, root=ROOT) == []


def test_a_region_without_its_end_is_refused_not_merged_with_the_next(tmp_path):
    doc = tmp_path / "doc.md"
    region = "<!-- generated: contest docs/runs/2026-12-21-h100/tune_gpu-evaluation.json -->\n"
    doc.write_text(region + "old\n\nhand-written text\n" + region + "old\n<!-- end generated -->\n")
    import pytest

    with pytest.raises(ValueError, match="has no '<!-- end generated -->'"):
        regenerate.update([str(doc)], root=ROOT)
    assert "hand-written text" in doc.read_text()


def test_a_bench_log_is_read_back_to_the_rows_it_printed():
    """Each row parsed from an older run's log prints (tables.bench_line) as the very line it came from."""
    from hicjax.study.tables import bench_line

    path = os.path.join(ROOT, "docs", "runs", "2026-12-21-h100", "bench-scale.log")
    lines = [ln.rstrip("\n") for ln in open(path) if "env-steps/s" in ln]
    rows = regenerate.bench_rows(path)
    assert len(rows) == len(lines) == 6
    assert [bench_line(r) for r in rows] == lines


def test_the_rows_table_lists_every_row_in_display_units(tmp_path):
    """A constructed rerun table: each row's variant and rollout, metrics in their display units (m as mm),
    trace columns with their own units, text as it is, a blank cell as a dash."""
    from hicjax.core.helpers import write_csv

    path = str(tmp_path / "rerun.csv")
    write_csv(path, [{"variant": "a", "rollout": 213, "neck_force_peak": 31.651, "null_leakage": 0.0152, "mode": "recovery",
                      "t": 3.1}, {"variant": "b", "rollout": 213, "neck_force_peak": 17.914, "null_leakage": None,
                                  "mode": "scanning", "t": 3.1}],
              ["variant", "rollout", "neck_force_peak", "null_leakage", "mode", "t"])
    table = regenerate.rows(path, "variant", "rollout", "neck_force_peak", "null_leakage", "mode", "t").splitlines()
    assert table[0] == "| variant | rollout | neck_force_peak [N] | null_leakage [mm] | mode | t [ms] |"
    assert table[2:] == ["| `a` | 213 | 31.7 | 15.2 | recovery | 3,100 |",
                         "| `b` | 213 | 17.9 | — | scanning | 3,100 |"]
    assert regenerate.rows(path, "variant=b", "rollout", "mode").splitlines()[2:] == ["| 213 | scanning |"]
    import pytest

    with pytest.raises(ValueError, match="no row has"):
        regenerate.rows(path, "variant=c", "mode")


def test_the_variants_table_counts_what_a_constructed_table_holds(tmp_path):
    """Two variants on three scenarios, values chosen by hand: the would-stop split by the run of lost commands,
    the controller's crossings with their discordant pairs, passivity, the least tank and the paired differences."""
    import pytest

    from hicjax.core.helpers import read_csv, write_csv

    fields = ["variant", "rollout", "would_stop", "command_lost_run", "neck_over_controller", "turn",
              "time_neck_over_limit", "time_reading_only_over", "passive", "books_closed", "tank_min", "scan_complete",
              "scan_force_rms_err", "neck_force_peak"]
    rows = [dict(variant="none", rollout=i, would_stop=False, command_lost_run=0, neck_over_controller=c, turn=True,
                 time_neck_over_limit=c, time_reading_only_over=0.0, passive=True, books_closed=True, tank_min=0.2,
                 scan_complete=True,
                 scan_force_rms_err=1.0 + 0.1 * i, neck_force_peak=12.0) for i, c in enumerate([0.0, 0.001, 0.0])]
    rows += [dict(variant="lossy", rollout=i, would_stop=s, command_lost_run=n, neck_over_controller=c, turn=True,
                  time_neck_over_limit=c, time_reading_only_over=0.002 * i, passive=i != 2, books_closed=True,
                  tank_min=0.1 + 0.01 * i,
                  scan_complete=i != 0, scan_force_rms_err=1.1 + 0.1 * i, neck_force_peak=11.5)
             for i, (s, n, c) in enumerate([(True, 25, 0.004), (True, 12, 0.0), (False, 3, 0.0)])]
    path = tmp_path / "rollouts.csv"
    write_csv(str(path), rows, fields)
    lines = regenerate.variants(str(path), "none").splitlines()
    assert lines[2] == "| `none` | 0 (0) | 1 (1; 1) | — | 1 | 0 | 3 | 0.2 | — | — | — |"
    # 2 stops, 1 of them after 25 lost in a row; one crossing of 4 ms, only here, and the base's only there
    # the F/T reading alone over the limit in rollouts 1 and 2
    assert lines[3] == ("| `lossy` | 2 (1) | 1 (1; 4) | 1 / 1 (1) | 1 | 2 | 2 | 0.1 | −33.33 [−176.76, +110.09] | "
                        "+0.100 [+0.100, +0.100] | −0.50 [−0.50, −0.50] |")
    with pytest.raises(KeyError, match="no column 'tank_max'"):
        read_csv(str(path), ("variant", "tank_max"))


def test_the_study_table_means_and_pairs_what_a_constructed_table_holds(tmp_path):
    """Three variants on four scenarios, values chosen by hand: the robot interface's events over every rollout
    (a failed rollout keeps its stop and its raw rate), the quality metrics over those that did not fail, passive
    only with the books closed, event metrics with their count; the 0/1 events paired as discordant pairs with
    McNemar's p, the rest as paired-t intervals, bold only where the interval excludes zero."""
    from hicjax.core.helpers import write_csv

    fields = ["variant", "rollout", "failed", "would_stop", "raw_rate_peak", "transition_tau_jump", "passive",
              "books_closed", "tank_min", "time_neck_over_limit", "neck_over_controller", "neck_force_peak",
              "scan_force_rms_err", "null_leakage", "scan_complete"]
    base = dict(failed=False, would_stop=False, raw_rate_peak=200.0, transition_tau_jump=0.1, passive=True,
                books_closed=True, tank_min=4.0, time_neck_over_limit=0.0, neck_over_controller=0.0,
                neck_force_peak=12.0, scan_force_rms_err=1.0, null_leakage="", scan_complete=True)
    rows = [dict(base, variant="default", rollout=i, null_leakage=0.002 if i < 2 else "") for i in range(4)]
    rows += [dict(base, variant="literal", rollout=0, would_stop=True, raw_rate_peak=4200.0, neck_force_peak=13.0,
                  null_leakage=0.004),
             dict(base, variant="literal", rollout=1, would_stop=True, raw_rate_peak=4000.0, books_closed=False,
                  time_neck_over_limit=0.003, neck_over_controller=0.003, neck_force_peak=21.0, null_leakage=0.006),
             dict(base, variant="literal", rollout=2, raw_rate_peak=200.0, neck_force_peak=12.0),
             dict(base, variant="literal", rollout=3, failed=True, would_stop=True, raw_rate_peak=9600.0,
                  neck_force_peak=40.0, scan_force_rms_err=9.0)]
    rows += [dict(base, variant="shifted", rollout=i, scan_force_rms_err=1.5, null_leakage=r["null_leakage"])
             for i, r in enumerate(rows[:4])]
    path = tmp_path / "rollouts.csv"
    write_csv(str(path), rows, fields)
    lines = regenerate.study(str(path), "default").splitlines()
    assert lines[0].startswith("| variant (4 rollouts each) | would stop the real robot [% of rollouts] |")
    assert lines[2] == "| `default` | 0 | 0.2 | 0.1 | 100 | 4 | 0 | 0 | 12 | 1 | 2 (2) | 100 | 0/4 |"
    # 3 of 4 would stop and the raw rate's mean over all 4 (the failed one's kept); passive 2 of the 3 that ran
    # (one with its books open); the neck's force and the RMS error over the 3 that ran; leakage over its 2 events
    assert lines[3] == "| `literal` | 75 | 4.5 | 0.1 | 66.7 | 4 | 33.3 | 1 | 15.3 | 1 | 5 (2) | 100 | 1/4 |"
    # stops 3 / 0 (p 0.25); raw rate +4.3 over 4 pairs (t 3.182 at 3 degrees of freedom); passive over the 3 that
    # ran; the neck's force over 3 (t 4.303); leakage over 2 (t 12.71); the failure 1 / 0
    assert lines[8] == ("| `literal` | 3 / 0 (p 0.25) | +4.30 [−1.85, +10.45] | 0 / 1 (p 1, n = 3) | "
                        "+3.33 [−8.92, +15.59] (n = 3) | 0.000 [0.000, 0.000] (n = 3) | +3.00 [−9.71, +15.71] (n = 2) | "
                        "0 / 0 (p 1, n = 3) | 1 / 0 (p 1) |")
    assert "| **+0.500 [+0.500, +0.500]** |" in lines[9], "a difference whose interval excludes zero is bold"


def test_the_paired_metrics_table_shows_means_and_differences_in_display_units(tmp_path):
    """Lengths in mm and booleans in % of rollouts; an event metric pairs only the scenarios where both have it;
    a failed rollout drops out of both sides; an unknown metric is named."""
    import pytest

    from hicjax.core.helpers import write_csv

    rows = [dict(variant="default", rollout=i, failed=False, null_leakage=[0.002, 0.004, "", 0.001][i],
                 scan_complete=[True, True, False, True][i]) for i in range(4)]
    rows += [dict(variant="no_avoiding", rollout=i, failed=i == 3, null_leakage=[0.001, 0.002, 0.003, 0.0][i],
                  scan_complete=[True, False, False, False][i]) for i in range(4)]
    path = tmp_path / "rollouts.csv"
    write_csv(str(path), rows, ["variant", "rollout", "failed", "null_leakage", "scan_complete"])
    lines = regenerate.paired_metrics(str(path), "default", "null_leakage", "scan_complete").splitlines()
    assert lines[0].startswith("| variant − `default` (paired, 95 % CI) | null_leakage [mm]: ")
    assert "scan_complete [% of rollouts]" in lines[0]
    # leakage over rollouts 0 and 1 (2 → 1, 4 → 2 mm: −1.5 ± 12.71 · 0.5); completion over 0–2 (t 4.303)
    assert lines[2] == ("| `no_avoiding` | 3 → 1.5; −1.5 [−7.85, +4.85] (2) | "
                        "66.7 → 33.3; −33.3 [−177, +110] (3) |")
    with pytest.raises(ValueError, match="no metric 'leakage'"):
        regenerate.paired_metrics(str(path), "default", "leakage")
    # BASE:VARIANTS pairs the base with those only (here the one there is; an unknown one is named)
    assert regenerate.paired_metrics(str(path), "default:no_avoiding", "null_leakage", "scan_complete").splitlines() == lines
    assert len(regenerate.paired_metrics(str(path), "no_avoiding:no_avoiding", "scan_complete").splitlines()) == 2
    with pytest.raises(ValueError, match="no variant \\['hard'\\]"):
        regenerate.paired_metrics(str(path), "default:hard", "scan_complete")
    # the same scenarios in two runs (another model): the variant in the first against itself in the second
    after = tmp_path / "after.csv"
    write_csv(str(after), [dict(r, variant="default") for r in rows[4:]] + [dict(r, variant="other") for r in rows[:4]],
              ["variant", "rollout", "failed", "null_leakage", "scan_complete"])
    runs = regenerate.paired_runs(str(path), str(after), "null_leakage", "scan_complete").splitlines()
    assert runs[0].startswith("| variant (paired, 95 % CI) | null_leakage [mm]: before → after; difference (n)")
    assert runs[2:] == ["| `default` | 3 → 1.5; −1.5 [−7.85, +4.85] (2) | 66.7 → 33.3; −33.3 [−177, +110] (3) |"]
    with pytest.raises(ValueError, match="no variant in common"):
        write_csv(str(after), [dict(r, variant="x") for r in rows[:4]], ["variant", "rollout", "failed",
                                                                       "null_leakage", "scan_complete"])
        regenerate.paired_runs(str(path), str(after), "null_leakage")


def test_the_contest_budget_table_reads_curves_and_budgets(tmp_path):
    """A constructed evaluation.json: a method's best validation within the budget ignores checkpoints past it."""
    import json

    ev = {"budget_env_steps": 20e6, "curves": {"cmaes": [[0, 2.0], [12e6, 1.5], [24e6, 1.2]]},
          "train_env_steps": {"cmaes": 24e6}, "wall_s": {"cmaes": 57.4}, "half_gain": {"cmaes": 12e6}}
    path = tmp_path / "evaluation.json"
    path.write_text(json.dumps(ev))
    table = regenerate.contest_budget(str(path)).splitlines()
    assert "best validation within 20.0 M" in table[0]
    assert table[2] == "| cmaes | 24.0 M | 57 | 12.0 M | 1.5 | 0.0: 2, 12.0: 1.5, 24.0: 1.2 |"
    ev["half_gain"]["cmaes"] = None  # never reached half the best gain
    path.write_text(json.dumps(ev))
    assert "| cmaes | 24.0 M | 57 | never | 1.5 |" in regenerate.contest_budget(str(path))


def test_the_findings_placeholders_compute_what_a_constructed_table_holds(tmp_path):
    """Each op of hicjax/findings.py on four scenarios of two variants, values chosen by hand; a bullet
    ends with the files it read, and a placeholder of an unknown op or file is an error."""
    import pytest

    from hicjax.core.helpers import write_csv
    from hicjax import findings

    rows = [{"variant": v, "rollout": i, "failed": False, "would_stop": stop, "neck_over_controller": over,
             "scan_force_rms_err": rms}
            for v, vals in (("a", [(True, 0.0, 1.0), (False, 0.002, 1.5), (False, 0.0, 2.0), (False, 0.004, 1.0)]),
                            ("b", [(False, 0.0, None), (False, 0.0, 2.0), (False, 0.0, 2.0), (False, 0.001, 2.5)]))
            for i, (stop, over, rms) in enumerate(vals)]
    write_csv(str(tmp_path / "r.csv"), rows, list(rows[0]))
    v = lambda spec: findings.value(spec, str(tmp_path))
    assert v("count r.csv variant=a neck_over_controller>0") == "2"
    assert v("count r.csv") == "8" and v("count r.csv would_stop=True") == "1"
    assert v("percent r.csv neck_over_controller>0 / variant=a") == "50 %"
    assert v("wilson r.csv neck_over_controller>0 / variant=b").startswith("25 % [4.6, 70]")
    assert v("max r.csv neck_over_controller 1000 variant=a") == "4"
    assert v("max r.csv scan_force_rms_err 1 variant=b") == "2.5"
    assert v("sum r.csv scan_force_rms_err variant=b") == "6.5", "the blank cell left out"
    assert v("paired r.csv a b scan_force_rms_err") == "+0.667 [−1.23, +2.56]"  # d = 0.5, 0, 1.5: a blank cell out
    with pytest.raises(ValueError, match="variants are"):
        v("paired r.csv a c scan_force_rms_err")
    with pytest.raises(ValueError, match="unknown op"):
        v("median r.csv x")
    with pytest.raises(FileNotFoundError):
        v("count missing.csv")
    (tmp_path / "f.yaml").write_text("- >-\n  {{count r.csv variant=b}} rollouts of b\n")
    assert findings.render(str(tmp_path / "f.yaml"), str(tmp_path)) == "- 4 rollouts of b (r.csv)\n"
