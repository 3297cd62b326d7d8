"""Table 2: the check of a social model's rules against the paper's reading of Table 2."""

from __future__ import annotations

import dataclasses
import json

from experiments.paper import results, table2
from experiments.run import folder as runfolder
from sgxcs.xcs import Rule

# The paper's Table 2 (the conditions with their 7 bits: 2 head bits, 5 pointing bits).
PAPER = [
    ("#######", 1, 0, 0, 0.99, 10312, 293),
    ("#######", 2, 0, 0, 0.98, 10353, 283),
    ("#######", 4, 0, 0, 0.99, 9962, 281),
    ("#######", 5, 0, 0, 0.99, 10345, 278),
    ("#######", 3, 0, 0, 0.99, 10290, 259),
    ("0######", 0, -1000, 0, 0.77, 6945, 215),
    ("#0#####", 0, 1000, 0, 0.76, 10736, 215),
    ("1######", 0, 1000, 0, 0.23, 10900, 67),
    ("#1#####", 0, -1000, 0, 0.21, 6811, 60),
]


def rules(rows) -> list[Rule]:
    return [Rule(*r) for r in rows]


def test_the_papers_table_2_passes_the_check():
    check = table2.check_social_rules(rules(PAPER), 5, 1.0)
    assert check["recovered"] and check["predictions_ok"] and check["pointing_ignored"]
    f = check["fittest_rule_predictions"]
    assert f["press_nod"] == {"ok": 5, "of": 5}
    assert f["press_shake"] == {"ok": 5, "of": 5}
    assert f["gaze"] == {"ok": 50, "of": 50}
    assert check["most_numerous_rules"]["press_nod"]["rule"]["condition"] == "#0#####"
    assert check["most_numerous_rules"]["press_shake"]["rule"]["condition"] == "0######"


def test_a_wrong_prediction_fails():
    rows = [r if r[0] != "#0#####" else ("#0#####", 0, 600, 0, 0.76, 10736, 215) for r in PAPER]
    check = table2.check_social_rules(rules(rows), 5, 1.0)
    # the fittest nod rule (#0#####, fitness 0.76) now predicts 600
    assert check["fittest_rule_predictions"]["press_nod"]["ok"] == 0
    assert not check["recovered"]


def test_inaccurate_rules_fail():
    rows = [r if r[1] != 3 else ("#######", 3, 0, 5.0, 0.99, 10290, 259) for r in PAPER]
    check = table2.check_social_rules(rules(rows), 5, 1.0)
    assert check["fittest_rule_predictions"]["gaze"] == {"ok": 40, "of": 50}
    assert not check["predictions_ok"]


def test_rules_that_read_the_pointing_fail_the_pointing_check():
    rows = [("#####1#", 2, 0, 0, 0.99, 10353, 400)] + PAPER
    check = table2.check_social_rules(rules(rows), 5, 1.0)
    assert check["predictions_ok"]  # every prediction is still right
    assert not check["most_numerous_rules"]["gaze_2"]["pointing_all_hash"]
    assert not check["recovered"]


def test_missing_rules_fail():
    check = table2.check_social_rules(rules(PAPER[:5]), 5, 1.0)
    assert check["fittest_rule_predictions"]["press_nod"]["ok"] == 0
    assert check["most_numerous_rules"]["press_nod"]["rule"] is None
    assert not check["recovered"]
    assert "none" in table2.check_text(check)


def test_table2_reads_the_social_model_of_the_first_sgxcs_run(tmp_path):
    from sgxcs.xcs import XCS

    social = XCS(7, 6)
    data = social.to_dict()
    data["config"]["N"] = 2000
    data["classifiers"] = [
        {
            **dataclasses.asdict(r),
            "action_set_size": 1.0,
            "time_stamp": 0,
        }
        for r in rules(PAPER)
    ]
    models = results.resolve_models(["xcs", "sgxcs"], 100, 10)
    manifest = results.make_manifest(models, 2, 100, 10, 10, [])
    d = results.run_dir(tmp_path, "buttons_sgxcs", 1)  # seed 0 has no saved model
    d.mkdir(parents=True)
    (d / "social_model.json").write_text(json.dumps(data))
    sgxcs = models[1]
    (d / "trials.csv").write_text("problem,mode\n" + "".join(f"{k},x\n" for k in range(100)))
    files = runfolder.record({n: d / n for n in ("trials.csv", "social_model.json")})
    summary = {"config": sgxcs.config, "seed": 1, "problems": 100, "files": files,
               "wall_s": 0.5, "headline": {}}
    (d / "summary.json").write_text(json.dumps(summary))
    text, check = table2.table2(tmp_path, manifest)
    assert check["recovered"] and check["seed"] == 1 and check["model"] == "buttons_sgxcs"
    lines = text.splitlines()
    header = lines.index("Cond\tAct\tPred\tErr\tFit\tExp\tNum")
    assert lines[header + 1] == "#######\t1\t0\t0\t0.99\t10312\t293"
    assert lines[header + 9] == "#1#####\t0\t-1000\t0\t0.21\t6811\t60"
    assert "Table 2 recovered: yes" in text


def test_table2_without_an_sgxcs_run(tmp_path):
    models = results.resolve_models(["xcs"], 100, 10)
    text, check = table2.table2(tmp_path, results.make_manifest(models, 1, 100, 10, 10, []))
    assert check is None and "no completed run" in text
